/* The entry point through which a DEM backend's adapter takes a coupled step without entering Python
 * (issue 13 item 1): a plain C struct handed over in a PyCapsule named SPHDEM_STEP_ENTRY_CAPSULE, so an
 * adapter built as another extension module (coupling/liggghts/bind_liggghts.cpp) needs no sphdem code,
 * only this header.
 *
 * step(context, rows, n, stride, dem_dt, forces): rows are the n spheres at the end of the DEM step, in
 * the order of the last Python visit, `stride` doubles each: x y z vx vy vz R and the DEM's other forces
 * on the sphere fx fy fz [SI] (stride 10). Returns
 *    1  the step was taken: forces (n x 3 [N]) hold the liquid's forces on the spheres;
 *    0  Python is due (a record, a progress line, a diagnostic, a changed sphere count): nothing was
 *       done, hand the step to Python;
 *   -1  the step failed: nothing usable in forces; Python raises the error (the loop keeps its message).
 */
#ifndef SPHDEM_COUPLING_STEP_ENTRY_H
#define SPHDEM_COUPLING_STEP_ENTRY_H

#define SPHDEM_STEP_ENTRY_CAPSULE "sphdem.step_entry"
#define SPHDEM_STEP_ENTRY_VERSION 1

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sphdem_step_entry {
  int version; /* SPHDEM_STEP_ENTRY_VERSION */
  void* context;
  int (*step)(void* context, const double* rows, int n, int stride, double dem_dt, double* forces);
} sphdem_step_entry;

#ifdef __cplusplus
}
#endif

#endif

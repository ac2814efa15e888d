"""Attach a YADE scene to an sphdem fluid peer through YADE's FoamCoupling engine.

Import this INSIDE yade's Python (the DEM script run by ``yade -x``). Typical script::

    from sphdem.yade import attach
    attach.init_mpi()                      # first, before building the scene
    ... build O.bodies and O.engines (with a NewtonIntegrator) ...
    fc = attach.couple(sphere_ids)         # FoamCoupling in point mode, before NewtonIntegrator
    O.run(n, True)
    attach.finish()                        # unambiguous terminate, MPI_Finalize, exit; no return

Protocol facts this relies on: docs/yade_foamcoupling_protocol.md (Debian yade
2023.02a). YADE is world rank 0, the fluid ranks are 1..P.
"""
import os
import sys

__all__ = ["CouplingSetupError", "init_mpi", "check_spheres", "couple", "set_bodies",
           "finish", "abort"]


class CouplingSetupError(RuntimeError):
    """The YADE side cannot be coupled as configured (raised before anything is exchanged)."""


_MPI = None      # mpi4py.MPI once init_mpi() ran
_coupling = None  # the FoamCoupling engine made by couple()


def _log(msg):
    print("[yade-attach] " + msg, file=sys.stderr, flush=True)


def init_mpi():
    """Initialise MPI the way the fluid peer expects: ``yade.utils.initMPI()`` (MPI_Init_thread +
    the collective ``MPI_Comm_split`` the peer matches), then mpi4py on top of it (for
    ``finish()``). Call it once, early. Returns (rank, size); YADE must be rank 0 of >= 2."""
    global _MPI
    if _MPI is not None:
        return _MPI.COMM_WORLD.Get_rank(), _MPI.COMM_WORLD.Get_size()
    if "mpi4py.MPI" in sys.modules and sys.modules["mpi4py.MPI"].Is_initialized():
        raise CouplingSetupError(
            "mpi4py already initialised MPI before attach.init_mpi(): the peer then waits for "
            "utils.initMPI()'s MPI_Comm_split, which never comes. Call attach.init_mpi() first "
            "(or start the peer with PeerOptions::yade_splits_comm = false).")
    from yade import utils
    utils.initMPI()
    from mpi4py import MPI  # MPI is already initialised: mpi4py only attaches to it
    _MPI = MPI
    rank, size = MPI.COMM_WORLD.Get_rank(), MPI.COMM_WORLD.Get_size()
    if rank != 0 or size < 2:
        abort("YADE is MPI rank %d of %d; it must be rank 0 with the fluid peer as ranks 1.. : "
              "launch with `mpirun -n 1 yade -j1 -n -x script.py : -n 1 <fluid program>` "
              "(sphdem.yade.launcher does this)" % (rank, size), code=2)
    return rank, size


def check_spheres(ids):
    """Return ``ids`` as a list of ints after checking each is an existing, non-clump body with a
    Sphere shape. FoamCoupling dereferences every listed body's shape as a Sphere (a non-sphere
    aborts YADE with SIGABRT), so anything else is refused here, before the run."""
    from yade import O
    from yade.wrapper import Sphere
    try:
        ids = [int(i) for i in ids]
    except (TypeError, ValueError):
        raise CouplingSetupError("body ids must be an iterable of integers, got %r" % (ids,))
    if len(set(ids)) != len(ids):
        raise CouplingSetupError("duplicate body ids in the coupled list")
    bad = []
    for i in ids:
        try:
            b = O.bodies[i] if 0 <= i < len(O.bodies) else None
        except IndexError:
            b = None
        if b is None:
            bad.append("%d (no such body)" % i)
        elif b.isClump or not isinstance(b.shape, Sphere):
            bad.append("%d (%s)" % (i, "clump" if b.isClump else type(b.shape).__name__))
        if len(bad) >= 5:
            break
    if bad:
        raise CouplingSetupError(
            "only existing spheres can be coupled to the fluid (FoamCoupling reads every body as "
            "a Sphere); refused: " + ", ".join(bad))
    return ids


def _check_density(ids):
    """FoamCoupling sends no masses: the liquid takes each sphere's mass as the scene's solids.density x
    its volume (for the drag's relaxation). `sphdem yade` passes that density as SPHDEM_SOLID_DENSITY
    [kg/m^3]; a sphere of another material would be relaxed with the wrong mass, so it is refused."""
    expected = os.environ.get("SPHDEM_SOLID_DENSITY")
    if not expected:
        return
    from yade import O
    expected = float(expected)
    bad = [(i, O.bodies[i].material.density) for i in ids
           if abs(O.bodies[i].material.density - expected) > 1e-9 * expected]
    if bad:
        raise CouplingSetupError(
            "sphere %d has material density %g kg/m^3, the liquid's scene says solids.density = %g: set "
            "solids.density in the scene to your spheres' density (%d sphere(s) differ)"
            % (bad[0][0], bad[0][1], expected, len(bad)))


def couple(ids, label="fc", insert=True):
    """Create the FoamCoupling engine for the spheres ``ids`` and return it.

    Always point mode (``isGaussianInterp`` is an uninitialised bool in this yade build and must
    be set), serial mode (``couplingModeParallel=False``). With ``insert`` the engine goes into
    ``O.engines`` right before the NewtonIntegrator (after the contact forces), which is where
    its forces must be added. The exchange interval follows the fluid's dt
    (``fc.dataExchangeInterval`` = floor(fluid dt / O.dt), read-only)."""
    global _coupling
    if _MPI is None:
        raise CouplingSetupError("call attach.init_mpi() before attach.couple()")
    from yade import O
    from yade.wrapper import FoamCoupling, NewtonIntegrator
    ids = check_spheres(ids)
    _check_density(ids)
    fc = FoamCoupling(label=label)
    fc.isGaussianInterp = False
    fc.couplingModeParallel = False
    fc.setNumParticles(len(ids))
    fc.setIdList(ids)
    if insert:
        engines = list(O.engines)
        pos = [k for k, e in enumerate(engines) if isinstance(e, NewtonIntegrator)]
        if not pos:
            raise CouplingSetupError("O.engines has no NewtonIntegrator: set up the engines "
                                     "before attach.couple() (or pass insert=False)")
        engines.insert(pos[0], fc)
        O.engines = engines
    _coupling = fc
    if os.environ.get("SPHDEM_WALLS_FROM_DEM") == "1":
        _send_walls()
    return fc


# The message that hands the liquid the scene's facets, once, before the first FoamCoupling exchange (its
# own messages are broadcasts and tagged sends of other tags; sphdem/yade/dem_walls.py receives it).
WALLS_TAG = 7171


def _engine_motion(e):
    """(velocity [m/s], rotation (angular velocity [rad/s], centre [m]) or None) of one kinematic engine: the
    rigid motion YADE gives its bodies each step (exact turn about the centre, then the velocity's shift)."""
    from yade.wrapper import HelixEngine, RotationEngine, TranslationEngine
    zero = [0.0, 0.0, 0.0]
    if isinstance(e, HelixEngine):  # YADE turns a helix about its zeroPoint and slides it along the axis
        axis = e.rotationAxis.normalized()
        return [float(v) * e.linearVelocity for v in axis], ([float(v) * e.angularVelocity for v in axis], list(e.zeroPoint))
    if isinstance(e, RotationEngine):
        if not e.rotateAroundZero:
            raise CouplingSetupError("a RotationEngine without rotateAroundZero turns each of bodies %s about its own "
                                     "centre: the liquid can follow a body set that moves rigidly only" % (list(e.ids)[:5],))
        axis = e.rotationAxis.normalized()
        return zero, ([float(v) * e.angularVelocity for v in axis], list(e.zeroPoint))
    if isinstance(e, TranslationEngine):
        return [float(v) * e.velocity for v in e.translationAxis.normalized()], None
    raise CouplingSetupError("bodies %s are moved by a %s: the liquid can follow walls that stand still or move by "
                             "TranslationEngine, RotationEngine(rotateAroundZero=True), HelixEngine and their "
                             "sums (CombinedKinematicEngine)" % (list(e.ids)[:5], type(e).__name__))


def _wall_motions(wall_ids):
    """{body id: (velocity, rotation or None)} of the walls that engines move, engines on one body adding up."""
    from yade import O
    from yade.wrapper import CombinedKinematicEngine, KinematicEngine
    motions = {}
    for e in O.engines:
        if e.dead or not isinstance(e, (KinematicEngine, CombinedKinematicEngine)):
            continue
        ids = [i for i in e.ids if i in wall_ids]
        if not ids:
            continue
        parts = list(e.comb) if isinstance(e, CombinedKinematicEngine) else [e]
        for part in parts:
            velocity, rotation = _engine_motion(part)
            for i in ids:
                v0, r0 = motions.get(i, ([0.0, 0.0, 0.0], None))
                if r0 is not None and rotation is not None:
                    raise CouplingSetupError("body %d is turned by two engines: the liquid follows one rotation (with "
                                             "any translations) per body" % i)
                motions[i] = ([a + b for a, b in zip(v0, velocity)], r0 if rotation is None else rotation)
    return motions


# A Box body's 8 corners (signs of its extents) and 12 triangles, facing outwards.
_BOX_SIGNS = [(x, y, z) for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)]
_BOX_TRIANGLES = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4), (2, 6, 7), (2, 7, 3),
                  (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]


def facet_groups():
    """The scene's walls, grouped by what moves them: facets and boxes as triangles (world corners (n, 3, 3)
    [m] at this instant), each group with its motion {'velocity', 'angular_velocity', 'centre', 'dt'} (the
    rigid step of the engines that move it, see _engine_motion) or None; each Wall body as a plane
    {'point', 'normal', 'both_sides' (its sense is 0)}, with a 'velocity' if it slides along itself. Bodies
    moved otherwise are refused, naming the engine: the liquid could not follow them without their states
    every step."""
    from yade import O
    from yade.wrapper import Box, Facet, Wall
    walls = {b.id: b for b in O.bodies if b is not None and isinstance(b.shape, (Facet, Box, Wall))}
    motions = _wall_motions(set(walls))

    def triangles(b):
        if isinstance(b.shape, Facet):
            return [[list(b.state.pos + b.state.ori * v) for v in b.shape.vertices]]
        e = b.shape.extents
        corners = [b.state.pos + b.state.ori * type(e)(sx * e[0], sy * e[1], sz * e[2]) for sx, sy, sz in _BOX_SIGNS]
        return [[list(corners[k]) for k in tri] for tri in _BOX_TRIANGLES]

    groups, by_motion = [], {}
    for i, b in walls.items():
        velocity, rotation = motions.get(i, ([0.0, 0.0, 0.0], None))
        if isinstance(b.shape, Wall):
            normal = [0.0, 0.0, 0.0]
            normal[b.shape.axis] = float(b.shape.sense or 1)
            if rotation is not None or abs(sum(v * n for v, n in zip(velocity, normal))) > 0:
                raise CouplingSetupError("wall %d moves off its own plane: the liquid's plane walls may only slide "
                                         "along themselves" % i)
            groups.append({"plane": {"point": list(b.state.pos), "normal": normal, "both_sides": b.shape.sense == 0},
                           "velocity": velocity if any(velocity) else None})
            continue
        key = (tuple(round(v, 12) for v in velocity),
               None if rotation is None else (tuple(round(v, 12) for v in rotation[0]), tuple(rotation[1])))
        by_motion.setdefault(key, []).extend(triangles(b))
    for (velocity, rotation), corners in by_motion.items():
        still = rotation is None and not any(velocity)
        motion = None if still else {"velocity": list(velocity), "dt": float(O.dt),
                                     "angular_velocity": [0.0, 0.0, 0.0] if rotation is None else list(rotation[0]),
                                     "centre": [0.0, 0.0, 0.0] if rotation is None else list(rotation[1])}
        groups.append({"corners": corners, "motion": motion})
    return groups


def _send_walls():
    groups = facet_groups()
    _log("handing the liquid %d facet(s) in %d group(s) as its walls"
         % (sum(len(g.get("corners", [])) for g in groups), len(groups)))
    _MPI.COMM_WORLD.send(groups, dest=1, tag=WALLS_TAG)


def set_bodies(ids, fc=None):
    """Change the coupled list (spheres only). The size is re-broadcast every exchange, so this is
    safe only when the next FoamCoupling action is an exchange: O.iter % dataExchangeInterval
    == 0 (between O.run() calls, or from a PyRunner placed before the engine). Before erasing a
    body from O.bodies, take it out of the list first."""
    fc = fc or _coupling
    if fc is None:
        raise CouplingSetupError("no FoamCoupling: call attach.couple() first")
    from yade import O
    ids = check_spheres(ids)
    interval = max(1, int(fc.dataExchangeInterval))
    if O.iter % interval != 0:
        raise CouplingSetupError(
            "set_bodies at iteration %d is not an exchange step (interval %d): YADE would apply "
            "the old forces to the new list until the next exchange" % (O.iter, interval))
    fc.setNumParticles(len(ids))
    fc.setIdList(ids)


def _remove_yade_temp_dir():
    """os._exit skips YADE's own clean-up, which would leave an empty yade-XXXX temp dir per run."""
    try:
        import shutil
        from yade import O
        shutil.rmtree(os.path.dirname(O.tmpFilename()), ignore_errors=True)
    except Exception:  # clean-up only; never let it mask the exit code
        pass


def finish(code=0):
    """End the coupled run cleanly and exit YADE with ``code`` (does not return).

    Broadcasts sz = -1 (the peer's unambiguous terminate; fc.killMPI() sends 10, which looks like
    a 10-body exchange), MPI_Finalize, then os._exit: leaving the script normally after the
    finalize would abort in YADE's MPI epilogue."""
    sys.stdout.flush()
    sys.stderr.flush()
    if _MPI is not None and not _MPI.Is_finalized():
        import numpy as np
        _MPI.COMM_WORLD.Bcast(np.array([-1], dtype=np.intc), root=0)
        _MPI.Finalize()
    sys.stdout.flush()
    sys.stderr.flush()
    _remove_yade_temp_dir()
    os._exit(int(code))


def abort(msg, code=1):
    """Print ``msg`` and exit YADE at once with a non-zero ``code`` (does not return). mpirun then
    ends the fluid ranks too (they would otherwise wait for the next exchange)."""
    _log("FATAL: " + str(msg))
    sys.stdout.flush()
    _remove_yade_temp_dir()
    os._exit(int(code) or 1)

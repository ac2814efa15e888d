"""The SPH liquid of a coupled run, whatever the DEM backend (YADE over FoamCoupling, LIGGGHTS in process).

A backend hands over the spheres as an (n, 7) array x y z vx vy vz radius [m, m/s, m] in a fixed order and
applies the returned (n, 3) forces [N] in the same DEM step. Per DEM step of length dt:

    begin(dt)      records due at the current time; liquid sub-steps when its own stable step is shorter
                   than dt (spheres move kinematically during them); kick + drift of the last sub-step
    finish(bodies) sphere states at t + dt; liquid rates at t + dt with them (eq 15 density, eq 6 pressure
                   and the drag law's forces), kick; returns the equal and opposite forces on the spheres,
                   averaged over the liquid's sub-steps

Both sides thus use forces evaluated at the same instant, and momentum is exchanged exactly: with n
sub-steps the liquid is kicked by the forces at the end of each, so the DEM gets their mean (the impulse
the liquid gave over the DEM step, divided by dt). The coupling also gets each sphere's DEM mass, the
DEM step and its weight, so the drag it hands over makes the DEM's explicit step an exact exponential
relaxation (coupling/include/sphdem/coupling/darcy.hpp, relaxation_factor) at any K dt / M. YADE calls
begin() before it waits for the spheres (the liquid's kick and drift overlap YADE's step); LIGGGHTS calls
step() = begin() + finish() from its fix.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time as wallclock

import numpy as np

from sphdem import _core
from sphdem.liquid import checkpoint
from sphdem.liquid.build import make_simulation
from sphdem.coupling.setup import make_coupling
from sphdem.coupling.drivers import Driver, SceneWallMotion
from sphdem.coupling.recorder import CoupledRecorder
from sphdem.liquid.output import ResultFile


def log(msg: str) -> None:
    print(f"[sphdem-fluid] {msg}", file=sys.stderr, flush=True)


def write_timings(f, timings: dict) -> None:
    """The /timings group of a coupled result file: one attribute per part [s] and the step counts.
    outside_liquid_s is the DEM's step plus the exchange and the waits, as the liquid's side measures it;
    the DEM backend adds its own split where it has one (dem_s, exchange_s: LIGGGHTS' fix)."""
    group = f.require_group("timings")
    for key, value in timings.items():
        group.attrs[key] = value


def describe_timings(t: dict) -> str:
    per_step = 1e3 / max(1, t["coupled_steps"])
    parts = [f"wall {t['wall_s']:.3g} s ({per_step * t['wall_s']:.3g} ms per coupled step)",
             f"liquid {t['liquid_s']:.3g} s", f"coupling {t['coupling_s']:.3g} s", f"recording {t['record_s']:.3g} s",
             f"glue {t['glue_s']:.3g} s (Python, sphere hand-over)", f"DEM + exchange + waits {t['outside_liquid_s']:.3g} s"]
    if "dem_s" in t:
        parts.append(f"(of which DEM {t['dem_s']:.3g} s, exchange {t['exchange_s']:.3g} s)")
    text = ", ".join(parts)
    if "cpp_steps" in t:
        text += f"; {t['cpp_steps']} of {t['coupled_steps']} coupled steps in C++"
    return text


class CoupledLiquid:
    def __init__(self, scene: dict, out_path: str, backend: str, restart_from: str | None = None,
                 drivers: list[Driver] | None = None):
        """`restart_from`: a liquid checkpoint of this scene (sphdem/coupling/checkpoint.py); the run then
        continues from it, appending to its result file cut back to the checkpoint. `drivers`: what moves
        or records besides the liquid (sphdem/coupling/drivers.py; sphdem.scene_drivers.scene_drivers(scene)
        gives a scene's); default the scene's own turning walls."""
        self.scene = scene
        if drivers is None:
            if scene.get("mixer") is not None:
                raise ValueError("a mixer scene's coupled liquid needs the mixer's driver: pass "
                                 "drivers=sphdem.scene_drivers.scene_drivers(scene)")
            drivers = [SceneWallMotion(scene)]
        self.drivers = list(drivers)
        extra_walls = [w for d in self.drivers for w in d.extra_walls()]
        saved = None
        if restart_from:
            self.sim, particles, counters, arrays = checkpoint.read(restart_from, scene, extra_walls, with_extra=True,
                                                                    attach=self._attach_at_checkpoint)
            saved = (counters, arrays)
            values = self.coupling_values
        else:
            self.sim, particles = make_simulation(scene, extra_walls)
            self.coupling, values = make_coupling(scene, self.sim)
            self.coupling_values = values
        law = values["drag_law"]
        constant = (f"c_KC = {values['kozeny_carman_multiplier']:.4g} ({values['kozeny_carman_multiplier_source']})"
                    if law == "kozeny_carman" else
                    f"C = {values['darcy_constant']} m^2 ({values['darcy_constant_source']})")
        log(f"{int((particles['kind'] == 0).sum())} liquid particles; {law} drag law, k_visc = "
            f"{values['viscous_multiplier']:.4g} ({values['viscous_multiplier_source']}), {constant}; DEM backend {backend}")
        self.result_file = ResultFile(out_path, scene, particles, self.sim, resume=saved[0]["resume"] if saved else None)
        self.result_file.f.attrs["coupling"] = str(values)
        self.result_file.f.attrs["dem_backend"] = backend
        first_wall = len(scene["walls"])  # each driver's extra walls follow the scene's, in driver order
        for d in self.drivers:
            d.attach(self.sim, self.result_file, first_wall, bool(saved))
            first_wall += len(d.extra_walls())
        # Sub-steps keep the automatic safety margin C / 0.3, and at least 10 % below the limit: the limit
        # is taken once per DEM step and may fall during its sub-steps (at C = 0.3 they would sit on it).
        self.courant_ratio = min(scene["time"]["courant"] / 0.3, 0.9)
        self.series_dt = scene["output"]["series_interval"]
        self.snap_dt = scene["output"]["snapshot_interval"]
        self.next_series = self.next_snap = 0.0
        self.bodies = self.forces = self.recorder = None
        self.dem_forces = None  # the DEM's own forces on the spheres this step, when the backend hands them [N]
        self.n_sub = 1
        self.logged_sub = (0, "")  # (sub-steps per DEM step, bound) last written to the log
        self._init_reach()
        self.reach_limited = bool(scene["coupling"].get("reach_update_steps"))  # the DEM's list may change
        self.list_changes_in_substeps = 0
        self.stepper = None  # the C++ per-step path, built by start() (_build_stepper)
        self.step_loop = None  # the steps between Python visits (arm_step_loop), on the stepper
        self.cpp_steps = 0  # coupled steps it took
        self.loop_steps = 0  # of them, taken by the step loop without entering Python
        self.selected = None
        self.dem_dt = float("nan")
        self.force_sum = None  # sum of tau_k F_k over the sub-steps of the DEM step under way [N s]
        self.substeps_total = self.exchanged_total = self.exchanges = 0
        self.explicit_drag_min = math.inf  # smallest explicit drag bound met so far [s]
        self.wall_before = 0.0  # coupled-loop wall time of the run's earlier segments [s] (restarts)
        # Where the coupled loop's wall time goes, as the liquid sees it [s] (this segment): inside begin()
        # and finish() (the liquid's stages, the coupling's, their Python glue) and, of that, recording.
        self.inside_s = self.record_s = 0.0
        self.start_wall = self.last_progress = wallclock.perf_counter()
        if saved:
            self._restore(*saved)

    def start(self, bodies: np.ndarray, dem_forces: np.ndarray | None = None) -> np.ndarray:
        """The first spheres (no step): liquid rates with them, and the forces on them. dem_forces: see
        finish()."""
        self.bodies = np.array(bodies, dtype=float)
        self.dem_forces = None if dem_forces is None else np.array(dem_forces, dtype=float)
        self._set_masses(self.bodies)
        self._set_spheres(self.bodies)
        self.sim.refresh_rates()
        self.recorder = CoupledRecorder(self.result_file, len(self.bodies))
        self.start_wall = self.last_progress = wallclock.perf_counter()
        self._build_stepper()
        return self._forces()

    def _build_stepper(self) -> None:
        """The C++ per-step path (sphdem._core.CoupledStepper), when every driver's motion is one it can do
        (turning walls without dummy particles, or none); SPHDEM_PYTHON_STEP=1 keeps every step in Python
        (tests/test_coupled_step.py compares the two)."""
        self.stepper = self.step_loop = None
        if os.environ.get("SPHDEM_PYTHON_STEP") == "1":
            return
        walls = [d.turning_walls(self.sim) for d in self.drivers]
        if any(w is None for w in walls):
            return
        solids = self.scene["solids"]
        stepper = _core.CoupledStepper(
            self.sim, self.coupling, courant_ratio=self.courant_ratio, reach=self.reach,
            add_radius_to_reach=self.coupling_values.get("sphere_model") == "finite_volume",
            periodic=self.periodic, fixed=bool(solids["fixed"]), release_time=float(solids["release_time"]))
        for index, w, arm, axes, pivot, axis, schedule, angle0 in (e for group in walls for e in group):
            stepper.add_turning_wall(index, w, arm, axes, pivot, axis, schedule.omega, schedule.ramp_time,
                                     schedule.start_time, schedule.stop_time, schedule.initial_angle, angle0)
        self.stepper = stepper
        if os.environ.get("SPHDEM_STEP_LOOP") != "0":
            self.step_loop = _core.CoupledStepLoop(stepper)

    def coupling_stats(self) -> dict:
        """The coupling's state in the bed at the last evaluation, per sphere within reach and per liquid
        particle (recorded by the mixer, sphdem/mixer/fluid_side.py)."""
        phi_s = np.asarray(self.coupling.sphere_solid_fraction)
        factor = np.asarray(self.coupling.sphere_relaxation)
        drag = np.asarray(self.coupling.sphere_drag_coefficients)
        touched = drag > 0
        out = {"sphere_solid_fraction": phi_s[touched],
               "liquid_solid_fraction": np.asarray(self.coupling.solid_fraction)[self.liquid_mask]}
        mass = getattr(self, "sphere_mass", None)
        if mass is not None and len(mass) == len(self.bodies) and math.isfinite(self.dem_dt):
            m = mass if self.selected is None else mass[self.selected]
            out["drag_ratio"] = (drag / factor * self.dem_dt / m)[touched]
        if self.forces is not None and self.bodies is not None and len(self.forces) == len(self.bodies) \
                and getattr(self, "sphere_weight", None) is not None and len(self.sphere_weight) == len(self.bodies):
            # every sphere: height [m], the liquid's vertical force on it and its weight [N] (the force budget by height)
            out["budget"] = np.stack([self.bodies[:, 2], self.forces[:, 2], self.sphere_weight[:, 2]], axis=1)
        v = self.coupling_values
        k_visc, c_kc = v["viscous_multiplier"], v["kozeny_carman_multiplier"]
        if v["drag_law"] == "kozeny_carman" and k_visc > 0:  # F_hat over its Stokes term (c_KC = 0)
            out["lambda_equivalent"] = np.array([_core.drag_correction(x, k_visc, c_kc) / _core.drag_correction(x, k_visc, 0.0)
                                                 for x in phi_s[touched]])
        return out

    def _other_forces(self, bodies: np.ndarray) -> np.ndarray:
        """The DEM's forces on each sphere besides the liquid's that the relaxation of the drag includes [N].

        LIGGGHTS hands them exactly (`dem_forces` of finish(): contacts, walls and gravity of the step, from
        the fix). Without them (YADE: FoamCoupling sends positions and velocities only) the weight M g,
        known exactly; the contacts are then left out: reconstructed from the DEM's last step
        (M (v_new - v_old) / dt minus the liquid force it was handed) they would make a resting bed's
        contacts carry its whole weight and drag, but a blade hitting spheres in a strongly coupled liquid
        then hands its impact, through (1 - phi), to the few light liquid particles around each sphere
        within one step, and the liquid blew up (measured: the soft-contact tiny mixer, 31 m/s at 0.02 s).
        So for a sphere with K dt / M >~ 1 the DEM sees its contact forces scaled by phi (as an inertia
        M / phi for the contacts), and the liquid carries the weight that the contacts do not: in a resting
        bed with liquid in its pores that is most of the bed's weight (docs/coupling.md)."""
        forces = getattr(self, "dem_forces", None)
        if forces is not None and forces.shape == (len(bodies), 3):
            return forces
        return self.sphere_weight

    def _set_masses(self, bodies: np.ndarray) -> None:
        """The DEM masses [kg] and step [s] the coupling needs for the drag's relaxation factor (the step is
        set again by every begin(); the scene's, when it has one, serves the first exchange)."""
        self._compute_masses(bodies)
        if self.scene["dem"]["dt"]:
            self.coupling.set_dem_time_step(self.scene["dem"]["dt"])

    def _compute_masses(self, bodies: np.ndarray) -> None:
        """Each sphere's DEM mass [kg] and weight [N], from its radius (the exchanged list may change)."""
        self.sphere_mass = self.scene["solids"]["density"] * (4.0 / 3.0) * math.pi * np.asarray(bodies)[:, 6] ** 3
        self.sphere_weight = self.sphere_mass[:, None] * np.asarray(self.scene["gravity"], float)[None, :]  # [N]

    def _list_changed(self, before: np.ndarray | None, after: np.ndarray) -> bool:
        """Whether the DEM handed over another list of spheres than the last (a reach-limited exchange,
        coupling.reach_update_steps): another count, or a row that is no longer the same sphere (one
        step moves a sphere by far less than its radius; `before` has been moved kinematically to the
        step's end)."""
        if before is None or len(before) != len(after):
            return True
        if not self.reach_limited or not len(after):
            return False
        moved = np.abs(after[:, 0:3] - before[:, 0:3]).max(axis=1)
        return bool(np.any(moved > 0.5 * after[:, 6]) or np.any(after[:, 6] != before[:, 6]))

    def _init_reach(self) -> None:
        self.liquid_mask = np.asarray(self.sim.kind) == 0
        self.reach = 2 * self.sim.config.fluid.smoothing_length * (1 + 1e-9)  # the kernel support [m]
        self.periodic = any(self.scene["domain"]["periodic"])

    def _attach_at_checkpoint(self, sim, arrays: dict) -> None:
        """The coupling of a restarted liquid, with the spheres of the checkpoint, so the step bounds (and
        with them the first step's sub-steps) are those the interrupted run had; checkpoint.read() then
        restores the saved rates over the recomputed ones."""
        self.sim = sim
        self.coupling, self.coupling_values = make_coupling(self.scene, sim)
        self._init_reach()
        self._set_masses(arrays["bodies"])
        self._set_spheres(arrays["bodies"])
        sim.refresh_rates()

    def write_checkpoint(self, path, dem_iter: int) -> None:
        """The liquid's half of a coupled checkpoint, after the exchange whose DEM step ends at `dem_iter`."""
        self.result_file.f.flush()  # what the checkpoint counts is on disk before the checkpoint exists
        groups = {"coupled": self.result_file.f["coupled"]["time"].shape[0]}
        for d in self.drivers:
            groups |= d.rows()
        counters = {
            "resume": {"series": self.result_file.n_series, "snapshots": self.result_file.n_snapshots,
                       "groups": groups},
            "dem_iter": dem_iter, "dem_dt": self.dem_dt, "n_sub": self.n_sub,
            "next_series": self.next_series, "next_snap": self.next_snap,
            "substeps_total": self.substeps_total, "exchanged_total": self.exchanged_total,
            "exchanges": self.exchanges, "explicit_drag_min": self.explicit_drag_min,
            "wall_before": self.wall_before + wallclock.perf_counter() - self.start_wall,
            "drivers": [d.state() for d in self.drivers]}
        checkpoint.write(path, self.sim, self.scene, self.sim.config.fluid.smoothing_length, counters,
                         extra={"bodies": self.bodies, "forces": self.forces})

    def _restore(self, counters: dict, arrays: dict) -> None:
        for key in ("dem_dt", "n_sub", "next_series", "next_snap", "substeps_total", "exchanged_total",
                    "exchanges", "wall_before", "explicit_drag_min"):
            setattr(self, key, counters[key])
        self.bodies, self.forces = arrays["bodies"], arrays["forces"]
        self._set_masses(self.bodies)
        self.recorder = CoupledRecorder(self.result_file, len(self.bodies), resume=True)
        self._build_stepper()
        # A checkpoint written before the drivers held the mixer's counters at its top level.
        states = counters.get("drivers") or [counters] * len(self.drivers)
        for d, state in zip(self.drivers, states):
            if state:
                d.restore(state)
            d.move(self.sim, self.sim.time)
        log(f"restarted from the checkpoint at t = {self.sim.time:.6g} s (DEM iteration {counters['dem_iter']}), "
            f"liquid step {self.sim.step_count}")

    def begin(self, dem_dt: float) -> None:
        entered = wallclock.perf_counter()
        self._begin(dem_dt)
        self.inside_s += wallclock.perf_counter() - entered

    def _begin(self, dem_dt: float) -> None:
        sim = self.sim
        self.dem_dt = dem_dt
        recording = wallclock.perf_counter()
        if sim.time >= self.next_series * (1 - 1e-12):
            self.result_file.sample(sim.diagnostics())
            self.recorder.sample(sim.time, self.bodies, self.forces)
            self.next_series += self.series_dt
        for d in self.drivers:
            d.record(sim.time, self.bodies, sim, coupling_stats=self.coupling_stats)
        # snapshot_interval 0: the first snapshot here, the last in close().
        if (self.snap_dt > 0 or self.result_file.n_snapshots == 0) and sim.time >= self.next_snap * (1 - 1e-12):
            self.result_file.snapshot(sim)
            self.next_snap += self.snap_dt
        self.record_s += wallclock.perf_counter() - recording
        limit, bound = sim.stable_limit()
        limit *= self.courant_ratio
        n_sub = max(1, math.ceil(dem_dt / limit * (1 - 1e-12)))
        self._log_substeps(n_sub, limit, dem_dt, bound)
        self.coupling.set_dem_time_step(dem_dt)
        tau = dem_dt / n_sub
        remaining, taken = dem_dt, 1
        self.force_sum = np.zeros((len(self.bodies), 3))  # sum of tau_k F_k over the sub-steps so far [N s]
        while remaining > tau * (1 + 1e-9):  # spheres move kinematically during the liquid's sub-steps
            self._begin_substep(tau)
            self.bodies[:, 0:3] += tau * self.bodies[:, 3:6]
            self._set_spheres(self.bodies)
            sim.end_step()
            self.force_sum += tau * self._forces()  # the liquid was kicked with these: the DEM gets their share
            remaining -= tau
            taken += 1
            # The limit is taken once per DEM step and may fall during it (a drag that grows as the liquid
            # moves in among the spheres): then the rest of the step is split again, evenly. (Momentum is
            # then exchanged to within the change of tau, not exactly: the even split keeps it exact.)
            now = sim.stable_limit()[0] * self.courant_ratio
            if tau > now:
                tau = remaining / math.ceil(remaining / now * (1 - 1e-12))
        self.n_sub = taken
        self.last_tau = remaining
        self._begin_substep(remaining)

    def _log_substeps(self, n_sub: int, limit: float, dem_dt: float, bound: str, t: float | None = None) -> None:
        """Said when the sub-cycling starts, changes its bound or changes by more than 25 %, so the log
        shows what holds the liquid back without a line per step (CoupledStepLoop queues the same lines,
        with their time t [s])."""
        n_sub = max(1, n_sub)
        last_n, last_bound = self.logged_sub
        if bound != last_bound or not 0.8 * last_n <= n_sub <= 1.25 * last_n:
            log(f"t = {self.sim.time if t is None else t:.4g} s: the liquid takes {n_sub} sub-step(s) per DEM step of {dem_dt:.3g} s "
                f"(its step {limit:.3g} s, set by the {bound})")
            self.logged_sub = (n_sub, bound)

    def finish(self, bodies: np.ndarray, dem_forces: np.ndarray | None = None) -> np.ndarray:
        entered = wallclock.perf_counter()
        forces = self._finish(bodies, dem_forces)
        self.inside_s += wallclock.perf_counter() - entered
        return forces

    def _finish(self, bodies: np.ndarray, dem_forces: np.ndarray | None = None) -> np.ndarray:
        # Kept without a copy (1 MB per step at 20k solids): both backends hand over a fresh array each
        # step, which the next begin() may move kinematically.
        before = self.bodies
        self.bodies = np.asarray(bodies, dtype=float)
        changed = self._list_changed(before, self.bodies)
        if changed:
            self._compute_masses(self.bodies)
        self.dem_forces = None if dem_forces is None else np.asarray(dem_forces, dtype=float)
        self._set_spheres(self.bodies)
        self.sim.end_step()
        self.substeps_total += self.n_sub
        self.exchanged_total += len(self.bodies)
        self.exchanges += 1
        forces = self._forces()
        if self.n_sub > 1 and changed:
            # The earlier sub-steps' forces belong to the spheres of the last list: their impulse cannot be
            # handed to this one, so the DEM gets this sub-step's force for the whole step. Counted and
            # reported (result attribute list_changes_in_substepped_steps); 0 in the mixers measured.
            self.list_changes_in_substeps += 1
            if self.list_changes_in_substeps == 1:
                log(f"t = {self.sim.time:.4g} s: the exchanged list changed within a sub-stepped DEM step "
                    f"({self.n_sub} sub-steps): the DEM gets the last sub-step's forces for it (counted)")
        elif self.n_sub > 1 and self.force_sum is not None and self.force_sum.shape == forces.shape:
            forces = self.forces = (self.force_sum + self.last_tau * forces) / self.dem_dt
        # What an explicit drag would have needed (with the implicit solver it does not bound the step).
        self.explicit_drag_min = min(self.explicit_drag_min, self.coupling.explicit_drag_limit)
        self._progress()
        return forces

    def step(self, bodies: np.ndarray, dem_dt: float, dem_forces: np.ndarray | None = None) -> np.ndarray:
        """One DEM step: begin() and finish(), or, when nothing is due in Python (a record, a snapshot, a
        driver's record), the same step in C++ (the stepper)."""
        self.sync_step_loop()
        if self._fast_step_possible(bodies):
            return self._fast_step(bodies, dem_dt, dem_forces)
        self.begin(dem_dt)
        return self.finish(bodies, dem_forces)

    def _fast_step_possible(self, bodies: np.ndarray) -> bool:
        if getattr(self, "stepper", None) is None or self.bodies is None:
            return False
        n = len(bodies)
        if len(self.bodies) != n or len(getattr(self, "sphere_mass", ())) != n:
            return False  # (the Python path then hands no masses, as _set_spheres does)
        return self.sim.time < self._python_due_at()

    def _python_due_at(self) -> float:
        """The liquid time [s] from which a step has something to do in Python: a series row, a snapshot,
        a driver's record (each due once t >= its threshold)."""
        due = self.next_series * (1 - 1e-12)
        if self.snap_dt > 0 or self.result_file.n_snapshots == 0:
            due = min(due, self.next_snap * (1 - 1e-12))
        return min([due] + [d.record_threshold() for d in self.drivers])

    def arm_step_loop(self, diagnostic_at: float = math.inf) -> bool:
        """Lets the backend's adapter take the next steps in C++ (CoupledStepLoop, through `step_entry`)
        until something is due in Python: a record (as _fast_step_possible), a step ending at or after
        diagnostic_at [s] (the caller's own sample), the next progress line. Needs the C++ path and the
        DEM's own forces on the spheres (LIGGGHTS hands them every step). Returns whether it is armed."""
        loop = self.step_loop
        if loop is None:
            return False
        n = 0 if self.bodies is None else len(self.bodies)
        forces = self.dem_forces
        due = self._python_due_at()
        if (not n or len(getattr(self, "sphere_mass", ())) != n or forces is None or forces.shape != (n, 3)
                or not self.sim.time < due):
            loop.disarm()
            return False
        progress_in = self.last_progress + self.scene["output"]["progress_interval"] - wallclock.perf_counter()
        loop.arm(self.bodies, forces, self.sphere_mass, due, diagnostic_at, progress_in, *self.logged_sub)
        return True

    @property
    def step_entry(self):
        """The step loop's C entry (a capsule; coupling/include/sphdem/coupling/step_entry.h) while it is armed."""
        return self.step_loop.entry if self.step_loop is not None and self.step_loop.armed else None

    def sync_step_loop(self) -> None:
        """Takes back what the step loop did since it was armed: the spheres' last state, the forces and the
        counters, and writes the log lines it queued. Called on every Python visit before anything else."""
        loop = self.step_loop
        if loop is None or not loop.steps:
            return
        k = loop.steps
        self.bodies, self.dem_forces, self.forces = loop.bodies, loop.other_forces, loop.forces
        self.selected_by_stepper = True
        self.dem_dt = loop.last_dem_dt
        self.n_sub = loop.last_substeps
        self.cpp_steps += k
        self.loop_steps += k
        self.substeps_total += loop.substeps
        self.exchanged_total += k * len(self.bodies)
        self.exchanges += k
        self.explicit_drag_min = min(self.explicit_drag_min, loop.explicit_drag_min)
        self.inside_s += loop.seconds
        for t, n_sub, limit, dem_dt, bound in loop.log_events:
            self._log_substeps(n_sub, limit, dem_dt, bound, t)
        loop.mark_read()  # read once (a visit may sync twice)

    def raise_step_loop_error(self) -> None:
        """The step loop's failure, raised as the Python path raises it (the adapter calls this)."""
        loop = self.step_loop
        message = loop.error if loop is not None else "the step loop failed"
        if loop is not None and loop.error_is_instability:
            raise _core.InstabilityError(message)
        raise RuntimeError(message)

    def _fast_step(self, bodies: np.ndarray, dem_dt: float, dem_forces: np.ndarray | None) -> np.ndarray:
        entered = wallclock.perf_counter()
        self.dem_dt = dem_dt
        end = np.asarray(bodies, dtype=float)
        start_other = self._other_forces(self.bodies)
        self.dem_forces = None if dem_forces is None else np.asarray(dem_forces, dtype=float)
        end_other = self._other_forces(end)
        forces, report = self.stepper.step(self.bodies, start_other, end, end_other, self.sphere_mass, dem_dt)
        self._log_substeps(math.ceil(dem_dt / report["first_limit"] * (1 - 1e-12)), report["first_limit"],
                           dem_dt, report["bound"])
        self.bodies, self.forces = end, forces
        self.selected_by_stepper = True
        self.n_sub = report["substeps"]
        self.cpp_steps += 1
        self.substeps_total += self.n_sub
        self.exchanged_total += len(end)
        self.exchanges += 1
        self.explicit_drag_min = min(self.explicit_drag_min, report["explicit_drag_limit"])
        self.inside_s += wallclock.perf_counter() - entered
        self._progress()
        return forces

    def end_without_spheres(self) -> None:
        """The DEM ended after begin(): finish the begun step with the last sphere states."""
        self.sim.end_step()

    def close(self, status: str, message: str, attrs: dict | None = None) -> float:
        """Final snapshot and frame, run status; returns the wall time of the coupled loop [s]."""
        self.sync_step_loop()
        wall = self.wall_before + wallclock.perf_counter() - self.start_wall
        f = self.result_file
        f.snapshot(self.sim)
        if status == "completed" and self.bodies is not None:
            for d in self.drivers:
                d.record(self.sim.time, self.bodies, self.sim, force=True, coupling_stats=self.coupling_stats)
        f.f.attrs["mean_exchanged_spheres"] = self.exchanged_total / max(1, self.exchanges)
        f.f.attrs["list_changes_in_substepped_steps"] = self.list_changes_in_substeps
        f.f.attrs["explicit_drag_limit_min_s"] = self.explicit_drag_min
        f.f.attrs["stage_seconds"] = str(self.sim.stage_seconds())
        for key, value in (attrs or {}).items():
            f.f.attrs[key] = value
        timings = self.timings(wall)
        dem_stats = json.loads((attrs or {}).get("dem_statistics", "{}"))
        if "dem_seconds" in dem_stats:  # the backend's own split (LIGGGHTS' fix times its gather/scatter)
            timings |= {"dem_s": dem_stats["dem_seconds"], "exchange_s": dem_stats["exchange_seconds"]}
        write_timings(f.f, timings)
        f.finish(status, message, wall, self.sim.step_count, self.sim)
        log(f"{status}: t = {self.sim.time:.4g} s, {self.sim.step_count} liquid steps ({self.substeps_total} "
            f"in coupled steps), wall {wall:.1f} s")
        log("time split: " + describe_timings(timings))
        return wall

    def timings(self, wall: float) -> dict:
        """The coupled loop's wall time split [s], for the /timings group (see write_timings). Of a
        restarted run, the liquid stages count from the restart and the wall from the start."""
        stages = self.sim.stage_seconds()
        coupling = stages.get("external", 0.0)
        engine = sum(stages.values())
        segment_wall = wallclock.perf_counter() - self.start_wall
        return {"wall_s": wall, "liquid_s": engine - coupling, "coupling_s": coupling, "record_s": self.record_s,
                # between the liquid's C++ stages: sub-step control, sphere hand-over, force sums (in
                # Python, or in the C++ stepper outside the engine's stages)
                "glue_s": max(0.0, self.inside_s - engine - self.record_s),
                "cpp_steps": self.cpp_steps,
                "loop_steps": self.loop_steps,  # of cpp_steps, those taken without entering Python
                # the DEM's step, the exchange and the waits for the other side: everything outside
                "outside_liquid_s": max(0.0, segment_wall - self.inside_s),
                "coupled_steps": self.exchanges, "liquid_steps": int(self.sim.step_count)}

    def _begin_substep(self, tau: float) -> None:
        self.sim.set_time_step(tau)
        t_new = self.sim.time + tau
        self.sim.begin_step()
        for d in self.drivers:
            d.move(self.sim, t_new)

    @property
    def selected(self) -> np.ndarray | None:
        """Indices of the spheres handed to the coupling at its last evaluation (None: all)."""
        if getattr(self, "selected_by_stepper", False):
            return None if self.periodic else self.stepper.selected
        return self._selected

    @selected.setter
    def selected(self, value) -> None:
        self._selected = value
        self.selected_by_stepper = False

    def _set_spheres(self, bodies: np.ndarray) -> None:
        """Hands the coupling the spheres within reach of the liquid: a sphere whose centre lies farther
        than its reach (2h; R + 2h for a finite-volume sphere) outside the liquid's bounding box has no liquid
        neighbour, so it exerts and feels nothing,
        and copying it and sorting it into the coupling's grid (40 ns per sphere, every sub-step) is
        wasted. Periodic domains hand over every sphere (the box test ignores images)."""
        self.selected = self._in_reach(bodies)
        b = bodies if self.selected is None else bodies[self.selected]
        solids = self.scene["solids"]
        held = solids["fixed"] or self.sim.time < solids["release_time"]
        mass = None
        if not held and len(getattr(self, "sphere_mass", ())) == len(bodies):
            mass = self.sphere_mass if self.selected is None else self.sphere_mass[self.selected]
        self.coupling.set_spheres(b[:, 0:3], b[:, 3:6], b[:, 6], mass)
        if mass is not None:
            other = self._other_forces(bodies)
            self.coupling.set_sphere_other_forces(other if self.selected is None else other[self.selected])

    def _in_reach(self, bodies: np.ndarray) -> np.ndarray | None:
        if self.periodic:
            return None
        reach = self.reach
        if self.coupling_values.get("sphere_model") == "finite_volume" and len(bodies):
            reach += float(bodies[:, 6].max())  # a finite-volume sphere's support is R + 2h
        return _core.rows_near_liquid(self.sim, bodies, reach)

    def _forces(self) -> np.ndarray:
        f = np.array(self.coupling.sphere_forces, dtype=float).reshape(-1, 3)
        if self.selected is not None:
            full = np.zeros((len(self.bodies), 3))
            full[self.selected] = f
            f = full
        self.forces = f
        return self.forces

    def _progress(self) -> None:
        now = wallclock.perf_counter()
        if now - self.last_progress <= self.scene["output"]["progress_interval"]:
            return
        d = self.sim.diagnostics()
        log(f"t = {self.sim.time:.4g}/{self.scene['time']['end']:.4g} s, DEM dt {self.dem_dt:.3g} s x "
            f"{self.n_sub} liquid sub-step(s), vmax {d['max_speed']:.3g} m/s, {len(self.bodies)} coupled spheres"
            + (f" ({len(self.selected)} within reach of the liquid)" if self.selected is not None else "")
            + "".join(f", {text}" for text in (driver.progress() for driver in self.drivers) if text))
        self.last_progress = now

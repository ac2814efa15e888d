"""U-tube through a porous block (paper sec 3.2, eqs 27-29): leg levels, Delta H(t), the fit and a plot.

Levels. Each leg's free-surface height is taken from the liquid VOLUME above the channel roof in that
leg, H = z_roof + N V_p / A_leg (V_p = m / rho0 the particles' volume at rest, A_leg the leg's
cross-section, N the number of particles above the roof plane, each counted with the part of its
height-dx cell above the plane, so that a lattice layer crossing the plane counts smoothly). It is
the quantity eq 27's derivation balances (volume flux through the block = rate of change of the leg
volumes), it resolves V_p / A_leg (0.01 m at dx = 1 m, 0.08 m at dx = 2 m) instead of dx, and it is
blind to single splashed particles. The highest particle
of each leg is returned too (`left_max`, `right_max`) as a check; it lies about dx/2 below the
volume level (the lattice top is the surface minus dx/2) and jumps with splashes. m / rho_i per
particle would be biased: the summation density is short near the free surface (by ~10 %), which
inflates the volume there.

Fit (eq 27): Delta H = Delta H0 exp(-2 K t / L), L the block length along the flow. log Delta H is
fitted by a straight line over a window that starts once Delta H has fallen to `start_fraction` of
Delta H0 (the start-up transient - the columns accelerating from rest and the block's start-up
pressure pulse - is over by then) and ends before Delta H falls below a floor, max(`floor_fraction`
Delta H0, 5 V_p / A_leg) (below it the level resolution and the residual offset left by the particle
lattice dominate). K = rate L / 2, k = K mu / (rho g) = K nu / g (eq 28), C = k phi^2 / (r^2 (1 - phi)^3)
(eq 29, r the sphere radius, phi the block's solid fraction).

Oscillation. Eq 27 is the overdamped limit of the manometer equation of a U-tube with a Darcy plug,
    Delta H'' + gamma Delta H' + omega0^2 Delta H = 0,  omega0^2 = 2 g / L_col,  gamma = g L / (K L_col),
whose slow root is 2K/L when gamma >> omega0. When Delta H changes sign by more than the floor the
response is a damped oscillation and eq 27 does not apply: the envelope (the extrema of |Delta H|,
one per half period) is fitted instead, sigma = envelope decay rate, omega = pi / (mean half period),
and K = omega0^2 L / (2 gamma) = (omega^2 + sigma^2) L / (4 sigma), which needs no column length.
Both the eq-27 reading of the envelope (K = sigma L / 2) and this one are returned, with
`regime` = 'oscillating'; these K include every loss of the tube (walls, artificial viscosity), so
compare with a run without the block (`control`) for the block's own share.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np

G = 9.81


def geometry(scene: dict) -> dict:
    """Legs, roof and block of a U-tube scene: the legs are the parts of the domain left and right of
    the box_outside wall (the roof over the horizontal part); the block is the union of the solids'
    lattices (empty without solids)."""
    roofs = [w["box_outside"] for w in scene["walls"] if "box_outside" in w]
    if not roofs:
        raise ValueError("not a U-tube scene: no box_outside wall (the roof between the legs)")
    roof = roofs[0]
    lo, hi = scene["domain"]["lo"], scene["domain"]["hi"]
    width = hi[1] - lo[1]
    geo = {"left": (lo[0], roof["lo"][0]), "right": (roof["hi"][0], hi[0]), "z_roof": roof["lo"][2],
           "area_left": (roof["lo"][0] - lo[0]) * width, "area_right": (hi[0] - roof["hi"][0]) * width,
           "width": width, "channel_height": roof["lo"][2] - lo[2]}
    lattices = scene["solids"]["lattices"]
    if lattices:
        blo = np.min([lat["lo"] for lat in lattices], axis=0)
        bhi = np.max([lat["hi"] for lat in lattices], axis=0)
        volume = float(np.prod(bhi - blo))
        from sphdem.scene.solids import sphere_list
        _, radii = sphere_list(scene)
        geo.update(block_lo=blo.tolist(), block_hi=bhi.tolist(), block_length=float(bhi[0] - blo[0]),
                   solid_fraction=float((4.0 / 3.0) * math.pi * (radii ** 3).sum() / volume),
                   sphere_radius=float(np.mean(radii)), n_spheres=int(len(radii)))
    return geo


def leg_levels(path: str | Path) -> dict:
    """Time series of both legs' levels from the snapshots of a run (fluid side HDF5)."""
    with h5py.File(path, "r") as f:
        scene = json.loads(f.attrs["scene"])
        mass = float(f["parameters"].attrs["particle_mass"])
        rho0 = float(f["parameters"].attrs["rest_density"])
        dx = float(f["parameters"].attrs["particle_spacing"])
        geo = geometry(scene)
        vp = mass / rho0
        rows = []
        for key in sorted(f["snapshots"]):
            g = f["snapshots"][key]
            x = g["position"][()]
            row = [float(g.attrs["time"])]
            for side in ("left", "right"):
                a, b = geo[side]
                leg = (x[:, 0] >= a) & (x[:, 0] <= b)
                # Each particle stands for a cell of height dx centred on it; the part of that cell above
                # the roof plane counts, so a lattice layer crossing the plane adds its volume smoothly.
                above = np.clip((x[leg, 2] - geo["z_roof"]) / dx + 0.5, 0.0, 1.0).sum()
                row += [geo["z_roof"] + above * vp / geo[f"area_{side}"], float(x[leg, 2].max()) if leg.any() else np.nan]
            rows.append(row)
        block = None
        if "block_lo" in geo:
            g0 = f["snapshots"][sorted(f["snapshots"])[0]]
            x0 = g0["position"][()]
            # Liquid volume fraction of the block at t = 0, over the lattice cells (side dx, centred on
            # the lattice points) that lie wholly inside it: kept particles x V_p / those cells' volume.
            lo_b, hi_b = np.array(geo["block_lo"]), np.array(geo["block_hi"])
            origin = np.array(scene["domain"]["lo"])
            first = np.ceil((lo_b - origin) / dx - 1e-9)          # first cell index starting at/after lo_b
            last = np.floor((hi_b - origin) / dx + 1e-9) - 1       # last cell ending at/before hi_b
            cells = np.prod(np.maximum(last - first + 1, 0))
            index = np.floor((x0 - origin) / dx)
            inside = np.all((index >= first) & (index <= last), axis=1)
            block = float(inside.sum() * vp / (cells * dx ** 3)) if cells > 0 else None
        status = str(f.attrs["status"])
        wall = float(f.attrs.get("wall_time_s", np.nan))
    rows = np.array(rows)
    order = np.argsort(rows[:, 0])
    rows = rows[order]
    keep = np.concatenate([[True], np.diff(rows[:, 0]) > 1e-9])  # the final snapshot may repeat a time
    rows = rows[keep]
    return {"time": rows[:, 0], "left": rows[:, 1], "left_max": rows[:, 2], "right": rows[:, 3],
            "right_max": rows[:, 4], "delta_h": rows[:, 1] - rows[:, 3], "level_resolution": vp / geo["area_left"],
            "liquid_fraction_in_block": block, "geometry": geo, "scene": scene, "dx": dx,
            "nu": scene["liquid"]["kinematic_viscosity"], "status": status, "fluid_wall_time_s": wall}


def _linear_fit(t, y):
    A = np.stack([np.ones_like(t), t], axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    pred = A @ coef
    ss_res = float(((y - pred) ** 2).sum())
    ss_tot = float(((y - y.mean()) ** 2).sum())
    return coef, (1.0 - ss_res / ss_tot) if ss_tot > 0 else float("nan")


def _permeability(K: float, nu: float, phi: float | None, r: float | None) -> dict:
    k = K * nu / G  # eq 28 with mu / rho = nu
    out = {"K": K, "permeability": k}
    if phi is not None and r is not None and K > 0:
        out["C_eq29"] = k * phi ** 2 / (r ** 2 * (1 - phi) ** 3)
    return out


def envelope(t: np.ndarray, dh: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, |extrema|, crossing times): the largest |Delta H| of each stretch between sign changes
    of Delta H beyond +-floor (the first stretch starts at t = 0)."""
    sign = np.zeros(len(dh), int)
    sign[dh > floor] = 1
    sign[dh < -floor] = -1
    times, peaks, crossings = [], [], []
    current, start = None, 0
    for i, s in enumerate(sign):
        if s == 0:
            continue
        if current is None:
            current, start = s, i
        elif s != current:
            seg = slice(start, i)
            j = start + int(np.argmax(np.abs(dh[seg])))
            times.append(t[j]); peaks.append(abs(dh[j]))
            prev = start + int(np.flatnonzero(sign[seg] == current)[-1])  # last point of the old sign
            crossings.append(0.5 * (t[prev] + t[i]))
            current, start = s, i
    if current is not None:  # the last stretch: only if it has a maximum inside (not still falling)
        seg = slice(start, len(dh))
        j = start + int(np.argmax(np.abs(dh[seg])))
        if j < len(dh) - 1 and len(crossings) > 0:
            times.append(t[j]); peaks.append(abs(dh[j]))
    return np.array(times), np.array(peaks), np.array(crossings)


def fit(levels: dict, start_fraction: float = 0.7, floor_fraction: float = 0.1,
        window: tuple[float, float] | None = None, omega0_squared: float | None = None) -> dict:
    """The eq 27 fit (or the envelope fit of an oscillation) of a leg_levels() result; see the module doc.
    omega0_squared [1/s^2] (e.g. from a run without the block) adds `inertia_corrected` to a monotonic
    fit: the slow root s of the manometer equation gives gamma = s + omega0^2 / s and
    K = omega0^2 L / (2 gamma), which eq 27's K = s L / 2 approaches when gamma >> omega0."""
    t, dh = levels["time"], levels["delta_h"]
    geo = levels["geometry"]
    dh0 = float(dh[0])
    floor = max(floor_fraction * abs(dh0), 5 * levels["level_resolution"])
    L = geo.get("block_length")
    phi, r = geo.get("solid_fraction"), geo.get("sphere_radius")
    out = {"delta_h0": dh0, "floor": floor, "block_length": L, "solid_fraction": phi, "sphere_radius": r, "nu": levels["nu"],
           "liquid_fraction_in_block": levels["liquid_fraction_in_block"], "t_end": float(t[-1])}
    oscillating = bool(np.any(dh * np.sign(dh0) < -floor))
    out["regime"] = "oscillating" if oscillating else "monotonic"
    # A rate that compares across regimes: the first time Delta H is down to half of Delta H0.
    half = np.flatnonzero(dh * np.sign(dh0) <= 0.5 * abs(dh0))
    out["t_half"] = float(t[half[0]]) if len(half) else float("nan")
    out["half_rate"] = math.log(2.0) / out["t_half"] if len(half) and out["t_half"] > 0 else float("nan")
    # Largest rise of |Delta H| above its running minimum before the first sign change (0 for a
    # monotonic decay; level noise gives a few V_p / A_leg).
    stop = np.flatnonzero(dh * np.sign(dh0) < 0)
    seg = np.abs(dh[: stop[0]] if len(stop) else dh)
    out["max_rebound"] = float((seg - np.minimum.accumulate(seg)).max())
    if not oscillating:
        if window is None:
            below_start = np.flatnonzero(dh <= start_fraction * dh0)
            t0 = float(t[below_start[0]]) if len(below_start) else float(t[0])
            below_floor = np.flatnonzero(dh < floor)
            t1 = float(t[below_floor[0] - 1]) if len(below_floor) else float(t[-1])
        else:
            t0, t1 = window
        sel = (t >= t0) & (t <= t1) & (dh > 0)
        out.update(window=[t0, t1], n_points=int(sel.sum()))
        if sel.sum() < 4:
            out.update(rate=float("nan"), r2=float("nan"), message="fewer than 4 samples in the fit window")
            return out
        (a, b), r2 = _linear_fit(t[sel], np.log(dh[sel]))
        rate = -float(b)
        out.update(rate=rate, r2=r2, fit_delta_h0=float(math.exp(a)), eq27_applies=True)
        if L:
            out.update(_permeability(rate * L / 2, levels["nu"], phi, r))
            if omega0_squared and rate > 0:
                gamma = rate + omega0_squared / rate
                out["inertia_corrected"] = {"omega0_squared": omega0_squared, "gamma": gamma,
                                            **_permeability(omega0_squared * L / (2 * gamma), levels["nu"], phi, r)}
        return out
    # Oscillating: envelope and half periods.
    te, pe, tc = envelope(t, dh, floor)
    out["eq27_applies"] = False
    out.update(envelope_times=te.tolist(), envelope_peaks=pe.tolist(), zero_crossings=tc.tolist())
    if len(tc) >= 2:
        out["period"] = float(2 * np.mean(np.diff(tc)))
    elif len(tc) == 1:
        out["period"] = float(4 * tc[0])  # from rest at t = 0: the first crossing is a quarter period
    if len(pe) >= 3:
        (a, b), r2 = _linear_fit(te, np.log(pe))
        sigma = -float(b)
        out.update(rate=sigma, r2=r2, window=[float(te[0]), float(te[-1])], n_points=int(len(pe)),
                   fit_delta_h0=float(math.exp(a)))
        if L and sigma > 0 and "period" in out:
            omega = 2 * math.pi / out["period"]
            out["omega0_squared"] = omega ** 2 + sigma ** 2
            out["manometer"] = _permeability((omega ** 2 + sigma ** 2) * L / (4 * sigma), levels["nu"], phi, r)
            out["eq27_reading_of_envelope"] = _permeability(sigma * L / 2, levels["nu"], phi, r)
    else:
        out.update(rate=float("nan"), r2=float("nan"), message="fewer than 3 extrema: run longer for an envelope")
    return out


def block_share(result: dict, control: dict) -> dict | None:
    """The block's own resistance when both the run and its control (no block) oscillate: the control's
    envelope rate is the tube's other losses (walls, artificial viscosity, free surfaces), so
    gamma_block = 2 (sigma - sigma_control) and K = omega0^2 L / (2 gamma_block)."""
    if result.get("regime") != "oscillating" or control.get("regime") != "oscillating":
        return None
    sigma, sigma_c = result.get("rate", float("nan")), control.get("rate", float("nan"))
    w2 = result.get("omega0_squared")
    L = result.get("block_length")
    if not (np.isfinite(sigma) and np.isfinite(sigma_c) and w2 and L):
        return {"message": "no envelope fit for the run or its control (fewer than 3 extrema)"}
    if sigma <= sigma_c:
        return {"sigma_block": sigma - sigma_c, "message": "the block adds no measurable damping"}
    gamma = 2 * (sigma - sigma_c)
    return {"sigma_block": sigma - sigma_c, "gamma_block": gamma,
            **_permeability(w2 * L / (2 * gamma), result["nu"], result.get("solid_fraction"), result.get("sphere_radius"))}


def plot(levels: dict, result: dict, path: str | Path, title: str = "", control: dict | None = None) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t, dh = levels["time"], levels["delta_h"]
    ax.plot(t, dh, "o-", ms=3, lw=1, label="SPH-DEM, volume-based levels")
    if control is not None:
        ax.plot(control["time"], control["delta_h"], "s-", ms=2, lw=0.8, color="0.55", label="no block (control)")
    tt = np.linspace(0, t[-1], 300)
    if result.get("regime") == "monotonic" and np.isfinite(result.get("rate", np.nan)):
        t0, t1 = result["window"]
        ax.plot(tt, result["fit_delta_h0"] * np.exp(-result["rate"] * tt), "r--", lw=1,
                label=f"eq 27 fit: rate {result['rate']:.3g} 1/s, R$^2$ = {result['r2']:.3f}")
        ax.axvspan(t0, t1, color="r", alpha=0.07, label=f"fit window {t0:.1f}-{t1:.1f} s")
    elif result.get("regime") == "oscillating" and np.isfinite(result.get("rate", np.nan)):
        env = result["fit_delta_h0"] * np.exp(-result["rate"] * tt)
        ax.plot(tt, env, "r--", lw=1, label=f"envelope: rate {result['rate']:.3g} 1/s, R$^2$ = {result['r2']:.3f}")
        ax.plot(tt, -env, "r--", lw=1)
        ax.plot(result["envelope_times"], np.sign(dh[0]) * np.array(result["envelope_peaks"]) *
                np.where(np.arange(len(result["envelope_peaks"])) % 2 == 0, 1, -1), "rx", ms=7)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_ylabel("Delta H = H_left - H_right [m]")
    ax.set_title(title or "U-tube through a porous block (paper sec 3.2)")
    ax.legend(fontsize=8)
    ax2.plot(t, levels["left"], "-", label="left leg (volume)")
    ax2.plot(t, levels["right"], "-", label="right leg (volume)")
    ax2.plot(t, levels["left_max"], ":", color="C0", lw=0.8, label="left leg (highest particle)")
    ax2.plot(t, levels["right_max"], ":", color="C1", lw=0.8, label="right leg (highest particle)")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("level z [m]")
    ax2.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return str(path)


def report(path: str | Path, png: str | Path | None = None, control_path: str | Path | None = None, **fit_args) -> dict:
    """Levels, fit and (optionally) the plot of one run; with control_path, the run without the block too."""
    levels = leg_levels(path)
    result = fit(levels, **fit_args)
    result.update(status=levels["status"], fluid_wall_time_s=levels["fluid_wall_time_s"], dx=levels["dx"],
                  coupling=levels["scene"]["coupling"])
    control = None
    if control_path is not None:
        control = leg_levels(control_path)
        result["control"] = fit(control, **fit_args)
        c = result["control"]
        if c.get("regime") == "oscillating" and np.isfinite(c.get("rate", np.nan)) and "period" in c:
            w2 = (2 * math.pi / c["period"]) ** 2 + c["rate"] ** 2
            if result["regime"] == "monotonic":
                result = {**fit(levels, omega0_squared=w2, **fit_args), **{k: result[k] for k in
                          ("status", "fluid_wall_time_s", "dx", "coupling", "control")}}
            else:
                result["block_share"] = block_share(result, c)
    if png is not None:
        result["plot"] = plot(levels, result, png, control=control)
    return result

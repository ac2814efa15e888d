"""DEM contact parameters of the mixer (linear spring-dashpot, eqs 9-11) and their stability check.

The printed eq 21 lacks its square root and inverse; the contact (half-period) time of a damped linear
spring is t_c = pi / sqrt(k_n/m_eff - c_n^2/(4 m_eff^2)), m_eff = m/2 for two equal spheres and m for a
sphere on a wall. Table 4's k_n = 7e7 N/m with a 0.5236 g sphere gives t_c = 6.1e-6 s, and its
c_n = 8000 N s/m is about 30 times the critical 2 sqrt(k_n m_eff) = 270 N s/m: over-damped (no rebound,
whatever the restitution 0.8 says) and, explicitly integrated, stable only below dt = 2 m_eff / c_n =
6.5e-8 s. At Table 3's dt = 5e-5 s it explodes. The paper's own remedy (sec 2.5) is the default here:
k_n such that the largest overlap stays at 1 % of the diameter, the damping from the restitution
coefficient (eq 11), and dt = t_c / steps_per_contact.

The 1 % rule needs a load: we take a head-on impact on a wall (m_eff = m, the larger overlap) at the
reference speed, by default the blade tip speed, the fastest a solid can be hit in the mixer:
k_n = m v^2 / (0.01 d)^2. The static weight of the bed gives a far smaller overlap (checked below).
"""
from __future__ import annotations

import math

from sphdem.scene.values import SceneError

CONTACT_SCHEMA = {
    "normal_stiffness": ("overlap_1pct", "k_n of a sphere-sphere contact [N/m], or 'overlap_1pct' (paper sec 2.5)"),
    "max_overlap": (0.01, "largest overlap / diameter the 'overlap_1pct' rule allows [-]"),
    "reference_speed": (None, "impact speed the overlap rule is sized for [m/s]; default: blade tip speed"),
    "restitution": (0.8, "normal coefficient of restitution e_n (Table 4), sets c_n by eq 11"),
    "normal_damping": (None, "c_n [N s/m]; default from the restitution"),
    "tangential_stiffness": (None, "k_t [N/m]; default 2/7 k_n (Table 4's ratio)"),
    "tangential_damping": (None, "c_t [N s/m]; default c_n / 2 (Table 4's ratio)"),
    "friction": (0.5, "Coulomb friction coefficient mu (Table 4)"),
    "steps_per_contact": (10, "DEM steps per contact time: dt = t_c / N when dem.dt is not given"),
}


def contact_time(k_n: float, c_n: float, m_eff: float) -> float:
    """Half period of the damped linear spring [s]; inf when over-damped."""
    omega2 = k_n / m_eff - c_n ** 2 / (4 * m_eff ** 2)
    return math.pi / math.sqrt(omega2) if omega2 > 0 else math.inf


def damping_from_restitution(e: float, k_n: float, m_eff: float) -> float:
    """eq 11: c_n = 2 sqrt(m_eff k_n) |ln e| / sqrt(ln^2 e + pi^2) [N s/m]."""
    return 2 * math.sqrt(m_eff * k_n) * abs(math.log(e)) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)


def stepped_impact(m_eff: float, k_n: float, c_n: float, speed: float, dt: float,
                   onset: float = 0.0) -> tuple[float, float]:
    """(largest overlap [m], restitution [-]) of a head-on impact at `speed` [m/s] on a linear spring-dashpot,
    stepped by velocity Verlet at dt [s] as the DEM steps it (the force from the half-step velocity, as
    LIGGGHTS and YADE take it). `onset` in [0, 1): where within a step the surfaces meet (0: exactly at
    the start of one, the hardest case; in a run it is spread evenly, see stepped_restitution)."""
    x, v, deepest = onset * speed * dt, -speed, 0.0  # x < 0: overlap
    force = lambda x, v: (-k_n * x - c_n * v) if x < 0 else 0.0
    a = force(x, v) / m_eff
    while True:
        v_half = v + 0.5 * dt * a
        x += dt * v_half
        a = force(x, v_half) / m_eff
        v = v_half + 0.5 * dt * a
        deepest = max(deepest, -x)
        if x > 0 and v > 0:
            return deepest, v / speed


def stepped_restitution(m_eff: float, k_n: float, c_n: float, dt: float, samples: int = 40) -> dict:
    """The restitution the DEM's step returns, over where in a step the contact begins (evenly spread
    in a run: the spheres' approach is not synchronised with the step): its mean, which sets how much
    energy a bed loses, and its range, the collision-to-collision error. Measured for two 10 mm spheres
    under the default contact (e = 0.8 by eq 11): mean 0.799 at t_c / 10 (range 0.788-0.836), 0.802 at
    t_c / 5 (0.758-0.892), 0.799 at t_c / 20 (0.796-0.816); an onset at the step's start is the range's top."""
    values = [stepped_impact(m_eff, k_n, c_n, 1.0, dt, onset=(j + 0.5) / samples)[1] for j in range(samples)]
    values.append(stepped_impact(m_eff, k_n, c_n, 1.0, dt, onset=0.0)[1])
    mean = sum(values[:-1]) / samples
    return {"mean": mean, "min": min(values), "max": max(values)}


def resolve_contact(contact: dict, diameter: float, density: float, tip_speed: float) -> dict:
    """Numbers for every contact key, plus m [kg], t_c [s] (sphere pair) and the default dt [s]."""
    mass = density * math.pi * diameter ** 3 / 6
    c = dict(contact)
    if c["normal_stiffness"] == "overlap_1pct":
        v = c["reference_speed"] if c["reference_speed"] is not None else tip_speed
        if not v > 0:
            raise SceneError("dem.contact.reference_speed must be > 0 m/s for the 'overlap_1pct' rule "
                             "(the blades do not move: give a speed)")
        c["normal_stiffness"] = mass * v ** 2 / (c["max_overlap"] * diameter) ** 2
        c["normal_stiffness_source"] = (f"overlap_1pct: wall impact at {v:.3g} m/s overlaps "
                                        f"{100 * c['max_overlap']:.3g} % of d")
    else:
        c["normal_stiffness_source"] = "scene"
    k_n = c["normal_stiffness"]
    if c["normal_damping"] is None:
        c["normal_damping"] = damping_from_restitution(c["restitution"], k_n, 0.5 * mass)
    if c["tangential_stiffness"] is None:
        c["tangential_stiffness"] = 2.0 / 7.0 * k_n
    if c["tangential_damping"] is None:
        c["tangential_damping"] = 0.5 * c["normal_damping"]
    c["sphere_mass"] = mass
    c["contact_time"] = contact_time(k_n, c["normal_damping"], 0.5 * mass)
    c["default_dt"] = c["contact_time"] / c["steps_per_contact"]
    return c


def check_contact(c: dict, dt: float, diameter: float, density: float, bed_height: float,
                  gravity: float) -> list[str]:
    """Raises SceneError when the contact set cannot be integrated at dt; returns notes for the log."""
    m, k_n, c_n = c["sphere_mass"], c["normal_stiffness"], c["normal_damping"]
    m_eff = 0.5 * m
    critical = 2 * math.sqrt(k_n * m_eff)
    remedy = ("Use the paper's remedy (sec 2.5), the default: dem.contact.normal_stiffness = 'overlap_1pct' "
              "with the damping from dem.contact.restitution and dem.dt left unset (t_c / steps_per_contact).")
    if c_n >= critical:
        raise SceneError(
            f"dem.contact.normal_damping = {c_n:.4g} N s/m is {c_n / critical:.1f} x the critical damping "
            f"{critical:.4g} N s/m of two {1e3 * m:.4g} g spheres with k_n = {k_n:.4g} N/m: the contact is "
            f"over-damped (no rebound) and an explicit step needs dt < 2 m_eff / c_n = {2 * m_eff / c_n:.3g} s. "
            + remedy)
    t_c = c["contact_time"]
    limit = t_c / c["steps_per_contact"]
    if dt > limit * (1 + 1e-9):
        raise SceneError(
            f"dem.dt = {dt:.4g} s is above t_c / {c['steps_per_contact']} = {limit:.3g} s, the contact time "
            f"t_c = {t_c:.3g} s of k_n = {k_n:.4g} N/m between {1e3 * m:.4g} g spheres: the DEM would be "
            f"inaccurate or unstable (the explicit limit is 2 / omega = {2 * t_c / math.pi:.3g} s). " + remedy)
    # Weight of the bed on its bottom layer: pressure rho_s phi g H (phi ~ 0.6) over one sphere's d^2.
    static_overlap = density * 0.6 * gravity * bed_height * diameter ** 2 / k_n / diameter
    return [f"DEM contact: k_n = {k_n:.4g} N/m ({c['normal_stiffness_source']}), c_n = {c_n:.4g} N s/m "
            f"({c_n / critical:.2f} x critical), t_c = {t_c:.3g} s, dt = {dt:.3g} s ({t_c / dt:.1f} steps per contact); the bed's weight overlaps its bottom layer by "
            f"{100 * static_overlap:.2g} % of d"]

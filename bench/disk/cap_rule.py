#!/usr/bin/env python3
"""Ke & Bray's disk on the 45 deg plane, its contact integrated alone: the tangential cap rule that
sets LIGGGHTS' and YADE's omega(1 s) apart from the case's (README, LIGGGHTS and YADE sections).

    python3 bench/disk/cap_rule.py PHI [--lever half|full] [--duration T]

prints omega(T) and v(T) for two rules: 'spring' (LIGGGHTS' tangential history and YADE's
ViscElPhys: the spring alone is tested against mu Fn and capped there, the dashpot added only below
the cap) and 'sum' (the case's: spring plus dashpot capped together, the spring then holding the
cap). Velocity Verlet from rest, released touching; the lever arm of the contact point is r - delta/2
(LIGGGHTS, `--lever half`) or r - delta (YADE, `--lever full`). Pure Python: about 10 s a run.
"""
import argparse
import math


def run(phi_deg, rule, lever, duration=1.0, dt=2e-6):
    r, rho = 1.0, 2650.0
    m = rho * math.pi * r * r  # per metre of thickness
    inertia = 0.5 * m * r * r
    kn, kt, zeta = 1e10, 1e9, 0.3
    gn, gt = 2 * zeta * math.sqrt(kn * m), 2 * zeta * math.sqrt(kt * m)
    beta, g = math.radians(45.0), 9.81
    gx, gy = g * math.sin(beta), -g * math.cos(beta)
    mu = math.tan(math.radians(phi_deg))
    arm = 0.5 if lever == "half" else 1.0
    state = {"y": r, "vx": 0.0, "vy": 0.0, "w": 0.0, "xi": 0.0}  # w: rolling downhill positive

    def forces(update):
        s = state
        d = r - s["y"]
        if d <= 0:
            s["xi"] = 0.0
            return m * gx, m * gy, 0.0
        cr = r - arm * d
        fn = max(kn * d - gn * s["vy"], 0.0)
        slip = s["vx"] - cr * s["w"]
        if update:
            s["xi"] += slip * dt
        cap = mu * fn
        if rule == "spring":
            ft = -kt * s["xi"]
            if abs(ft) > cap:
                ft = math.copysign(cap, ft)
                if update:
                    s["xi"] = -ft / kt
            else:
                ft -= gt * slip
        else:
            ft = -kt * s["xi"] - gt * slip
            if abs(ft) > cap:
                ft = math.copysign(cap, ft)
                if update:
                    s["xi"] = -ft / kt
        return m * gx + ft, m * gy + fn, -ft * cr

    fx, fy, tq = forces(False)
    half = 0.5 * dt
    for _ in range(int(round(duration / dt))):
        s = state
        s["vx"] += half * fx / m
        s["vy"] += half * fy / m
        s["w"] += half * tq / inertia
        s["y"] += dt * s["vy"]
        fx, fy, tq = forces(True)
        s["vx"] += half * fx / m
        s["vy"] += half * fy / m
        s["w"] += half * tq / inertia
    return state["w"], state["vx"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("phi", type=float, help="friction angle, degrees")
    p.add_argument("--lever", choices=["half", "full"], default="half")
    p.add_argument("--duration", type=float, default=1.0)
    a = p.parse_args()
    for rule in ("spring", "sum"):
        w, v = run(a.phi, rule, a.lever, a.duration)
        print(f"phi {a.phi:g} rule {rule:6s} lever r - {'1/2 ' if a.lever == 'half' else ''}delta: omega {w!r} rad/s, v {v!r} m/s")


if __name__ == "__main__":
    main()

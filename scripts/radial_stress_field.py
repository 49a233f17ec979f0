#!/usr/bin/env python3
"""The tables of docs/hopper_flow.md, *Jenike's radial stress field at δ ≈ 22°*: the mass-flow
limits of the radial stress field (:mod:`fenicsgran.radial_field`) for Mohr–Coulomb with the
Haar–von Kármán hypothesis against Jenike's conical formula and plane chart, and for the coaxial
Mises–Schleicher cone of the Hencky-cone model (ϰ = 0.38, 0.5, 0.643).  About 30 min on one
core::

    .venv/bin/python scripts/radial_stress_field.py
"""
import numpy as np

from fenicsgran.analytic import jenike_conical_half_angle
from fenicsgran.radial_field import D2R, RadialStressField, limit_field_angle, velocity_ratio


def jenike_formula(delta, phiw):
    """Jenike's conical θc (deg), NaN outside the formula's range."""
    theta = jenike_conical_half_angle(delta, phiw)
    return np.nan if theta is None else theta


def fmt(x):
    """A limit angle for the tables ('none<89' where fields exist up to 89°)."""
    return '  none<89' if np.isinf(x) else f'{x:9.2f}'


if __name__ == '__main__':
    print('=== Step 2a: MC + Haar-von Karman cone: existence limit (Jenike criterion) vs formula ===')  # noqa: E501
    print(' delta phi_w | limit(stress only) limit(also f>0) | formula  diff | s0->0 field theta+chi, alpha(delta)')  # noqa: E501
    for d in (30, 40, 50, 60):
        k = np.sin(d * D2R)
        m, mv = RadialStressField('mc_cone', k), RadialStressField('mc_cone', k, vel=True)
        a = limit_field_angle(m)
        alpha = 90 - 0.5 * np.degrees(np.arccos((1 - k) / (2 * k)))
        for pw in (10, 20, 30):
            if pw >= d:
                continue
            tc, tv, jf = m.theta_c(pw), mv.theta_c(pw), jenike_formula(d, pw)
            print(f' {d:5.0f} {pw:5.0f} | {fmt(tc)}          {fmt(tv)}       | {jf:7.2f} {tc - jf:5.2f} |'  # noqa: E501
                  f' {a:7.3f} {alpha:7.3f}', flush=True)
    print()
    print('=== Step 2b: MC plane wedge, delta = 40: existence limit vs Jenike chart ===')
    k = np.sin(40 * D2R)
    m, mv = RadialStressField('mc_plane', k), RadialStressField('mc_plane', k, vel=True)
    for pw, chart in ((10, 50.0), (20, 34.5), (30, 20.0)):
        print(f' phi_w={pw:3d}: stress only {fmt(m.theta_c(pw))}  also f>0 {fmt(mv.theta_c(pw))}'
              f'   chart {chart}', flush=True)
    print()
    print('=== Step 3: coaxial Drucker-Prager (Mises-Schleicher) radial field (f > 0 enforced) ===')
    for ka, pws in ((0.38, (10, 15, 20, 25)), (0.5, (10, 20)), (0.643, (10, 20, 30))):
        dc, dp = RadialStressField('dp_cone', ka), RadialStressField('dp_plane', ka)
        sda = dc.sin_delta(np.pi / 2)
        da = np.degrees(np.arcsin(sda))
        mch = RadialStressField('mc_cone', sda, vel=True)
        print(f' kappa={ka}: plane delta = asin(kappa) = {np.degrees(np.arcsin(ka)):.2f};'
              f' cone delta on the axis = {da:.2f}')
        print('  phi_w | DP cone  delta_wall | formula(d_axis) MC-HvK cone(d_axis,f>0) | DP plane(f>0) MC plane(stress only)')  # noqa: E501
        for pw in pws:
            psw = dc.psi_wall(pw * D2R)
            dw = np.degrees(np.arcsin(dc.sin_delta(psw))) if np.isfinite(psw) else np.nan
            with np.errstate(invalid='ignore'):
                jf = jenike_formula(da, pw)
            print(f'  {pw:5.0f} | {fmt(dc.theta_c(pw))} {dw:7.2f}    | {jf:8.2f}  {fmt(mch.theta_c(pw))}'  # noqa: E501
                  f'              | {fmt(dp.theta_c(pw))} {fmt(RadialStressField("mc_plane", ka).theta_c(pw))}', flush=True)  # noqa: E501
    print()
    print('=== wall/axis velocity f(theta_w)/f(0) on the radial field (cone), kappa = 0.38 ===')
    dc = RadialStressField('dp_cone', 0.38)
    for pw in (10, 20):
        print(f'  phi_w={pw}: ' + '  '.join(f'{t}deg:{velocity_ratio(dc, pw, t):.3g}'
                                           for t in (10, 20, 27.5, 40, 55, 67.5, 80)), flush=True)

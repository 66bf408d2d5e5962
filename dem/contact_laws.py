"""Contact laws: small pure Numba functions composed by :func:`contact_response`.

Order of sub-models (style.md): geometry (by the caller) -> normal (elastic/hysteretic +
damping) -> friction limit -> tangential -> rolling.  Every law reads its parameters from a
row ``table[a, b, :]`` of a parameter table (``dem.materials``) and its state from a row
``hist[k, :]`` of the contact-history store (layout below).  Sign conventions follow physics
reference §0: ``n`` points from j to i, ``v_n = v_rel . n`` is negative while approaching, the
scalar normal force is positive when repulsive, and returned vectors act on particle i.

Model choices (physics reference §10), each tested in ``tests/dem``:
- Hertz-Mindlin no-slip with Tsuji/EDEM damping ``gamma = 2 sqrt(5/6) zeta sqrt(S m*)``.
- EEPA after Thakur et al. (2014) / Morrissey (2013) with the LIGGGHTS-port choices: k1 =
  (4/3) E* sqrt(R*) for n != 1 and 2 E* R* for n = 1 (or a direct override), a_p = sqrt(2 R* dp),
  f_min = f0 - 1.5 pi dgamma a_p, well depth capped at 0.5 k2 dp^n, damping on the tangent
  stiffness of the active branch (times sqrt(5/6) for n != 1).
- Coulomb limit on the spring part, ``|F_t| <= mu_s |F_n|`` with the total normal force
  (variant (a) of §1.6, as LIGGGHTS `tangential history`); on slip the spring is reset and no
  tangential damping is added.
- Rolling resistance on the relative rolling spin ``w_r = (w_i - w_j) - ((w_i - w_j).n) n``
  (objective, vanishes for a rigidly co-rotating pair), with R_r = R* and the hysteretic normal
  force |f_hys| (damping excluded); type C uses the tangent normal stiffness.
"""

import math

from .jit import inline_kernel as kernel
from .materials import (
    P_DAMPING_RATIO,
    P_EFF_SHEAR,
    P_EFF_YOUNG,
    P_K1_OVERRIDE,
    P_PLASTICITY,
    P_PULL_OFF,
    P_ROLLING_DAMPING,
    P_ROLLING_FRICTION,
    P_SHEAR_RATIO,
    P_SLOPE_EXP,
    P_STATIC_FRICTION,
    P_SURFACE_ENERGY,
    P_TANGENTIAL_MULT,
    P_TENSILE_EXP,
)

# History layout, one row per contact.
H_XI = 0  # tangential spring xi (3) [m]
H_MR = 3  # rolling spring moment (3) [N m], type C only
H_DPN = 6  # EEPA plastic overlap raised to n, dp^n [m^n]
H_DPREV = 7  # overlap at the previous step [m]
H_ACTIVE = 8  # 1.0 while the contact exists
H_DMAX = 9  # largest overlap reached [m] (output only)
N_STATE = 10  # columns above are contact state, carried across rebuilds and checkpoints
H_OUT = 10  # pair rows only: force (3) and torque (3) on j, written by the pair loop
N_HIST = 16  # 128 bytes a row: H_ACTIVE and the outputs share a cache line

NORMAL_HERTZ, NORMAL_EEPA = 0, 1
ROLLING_NONE, ROLLING_CONSTANT_TORQUE, ROLLING_ELASTIC_PLASTIC = 0, 1, 2
NORMAL_MODELS = {"hertz": NORMAL_HERTZ, "eepa": NORMAL_EEPA}
ROLLING_MODELS = {
    "none": ROLLING_NONE,
    "constant_torque": ROLLING_CONSTANT_TORQUE,
    "elastic_plastic": ROLLING_ELASTIC_PLASTIC,
}

SQRT_5_6 = math.sqrt(5.0 / 6.0)


@kernel
def hertz_normal(table, a, b, delta, vn, r_eff, m_eff):
    """Hertz elastic force and Tsuji damping (physics §4).

    Returns (f_elastic [N], f_damping [N], tangent stiffness S_n = 2 E* sqrt(R* delta) [N m-1],
    sqrt(R* delta) [m], damping coefficient gamma_n [N s m-1]).
    """
    e_eff = table[a, b, P_EFF_YOUNG]
    sq = math.sqrt(r_eff * delta)
    s_n = 2.0 * e_eff * sq
    f_el = (4.0 / 3.0) * e_eff * sq * delta
    gamma = 2.0 * SQRT_5_6 * table[a, b, P_DAMPING_RATIO] * math.sqrt(s_n * m_eff)
    return f_el, -gamma * vn, s_n, sq, gamma


@kernel
def eepa_k1(table, a, b, r_eff):
    """EEPA virgin-loading stiffness k1 [N m^-n] (physics §1.2)."""
    k1 = table[a, b, P_K1_OVERRIDE]
    if k1 > 0.0:
        return k1
    if table[a, b, P_SLOPE_EXP] == 1.0:
        return 2.0 * table[a, b, P_EFF_YOUNG] * r_eff
    return (4.0 / 3.0) * table[a, b, P_EFF_YOUNG] * math.sqrt(r_eff)


@kernel
def eepa_adhesive_stiffness(f0, dgamma, dpn, k2, n, chi, r_eff):
    """k_adh [N m^-chi] of the adhesive branch F = f0 - k_adh delta^chi (physics §1.3).

    Returns 0 without plastic history or without surface energy (then the branch is the
    constant pull-off force f0).
    """
    if dpn <= 0.0 or dgamma <= 0.0:
        return 0.0
    dp = dpn ** (1.0 / n)
    a_p = math.sqrt(2.0 * r_eff * dp)
    well = 1.5 * math.pi * dgamma * a_p  # f0 - f_min
    cap = 0.5 * k2 * dpn
    if well > cap:
        well = cap
    dmin = (dpn - well / k2) ** (1.0 / n)
    return well / dmin**chi


@kernel
def eepa_normal(table, a, b, hist, k, delta, vn, r_eff, m_eff):
    """EEPA hysteretic normal force with history (physics §1.4, eq. set of Thakur et al. 2014).

    Updates ``hist[k, H_DPN]`` (dp^n), ``H_DPREV`` and ``H_DMAX``.  Returns (f_hys [N]
    including f0, f_damping [N], tangent stiffness of the active branch [N m-1]).
    """
    lam = table[a, b, P_PLASTICITY]
    n = table[a, b, P_SLOPE_EXP]
    chi = table[a, b, P_TENSILE_EXP]
    f0 = table[a, b, P_PULL_OFF]
    k1 = eepa_k1(table, a, b, r_eff)
    k2 = k1 / (1.0 - lam)
    dn = delta**n
    dpn = hist[k, H_DPN]
    if lam * dn > dpn:  # dp = lam^(1/n) delta_max
        dpn = lam * dn
    kadh = eepa_adhesive_stiffness(f0, table[a, b, P_SURFACE_ENERGY], dpn, k2, n, chi, r_eff)
    f_load = k1 * dn
    f_unload = k2 * (dn - dpn)
    f_adh = -kadh * delta**chi
    dn1 = delta ** (n - 1.0)
    if f_unload >= f_load:  # virgin loading (delta >= delta_max)
        f = f_load
        k_tan = n * k1 * dn1
    elif f_unload > f_adh:  # unloading / elastic reloading on slope k2
        f = f_unload
        k_tan = n * k2 * dn1
    elif delta > hist[k, H_DPREV]:
        # reloading from the adhesive branch: a new k2 line through the turning point, the
        # previous step's overlap (§1.4 item 4, as LIGGGHTS-PUBLIC)
        dprev = hist[k, H_DPREV]
        dpn = dprev**n + (kadh / k2) * dprev**chi
        f = k2 * (dn - dpn)
        k_tan = n * k2 * dn1
    else:  # adhesive branch
        f = f_adh
        k_tan = chi * kadh * delta ** (chi - 1.0)
    hist[k, H_DPN] = dpn
    hist[k, H_DPREV] = delta
    if delta > hist[k, H_DMAX]:
        hist[k, H_DMAX] = delta
    c = 1.0 if n == 1.0 else SQRT_5_6
    gamma = 2.0 * c * table[a, b, P_DAMPING_RATIO] * math.sqrt(m_eff * k_tan)
    return f0 + f, -gamma * vn, k_tan


@kernel
def tangential_force(hist, k, nx, ny, nz, vtx, vty, vtz, kt, gamma_t, fn_limit, dt):
    """Mindlin no-slip tangential spring with Coulomb limit (physics §1.6, §4).

    ``fn_limit = mu_s |F_n|``.  Updates ``hist[k, H_XI:H_XI+3]``; returns F_t on i [N].
    """
    x = hist[k, H_XI] + vtx * dt
    y = hist[k, H_XI + 1] + vty * dt
    z = hist[k, H_XI + 2] + vtz * dt
    dot = x * nx + y * ny + z * nz
    x -= dot * nx
    y -= dot * ny
    z -= dot * nz
    fx = -kt * x
    fy = -kt * y
    fz = -kt * z
    fs2 = fx * fx + fy * fy + fz * fz
    if fs2 > fn_limit * fn_limit:
        ratio = fn_limit / math.sqrt(fs2)
        fx *= ratio
        fy *= ratio
        fz *= ratio
        if kt > 0.0:
            x = -fx / kt
            y = -fy / kt
            z = -fz / kt
    else:
        fx -= gamma_t * vtx
        fy -= gamma_t * vty
        fz -= gamma_t * vtz
    hist[k, H_XI] = x
    hist[k, H_XI + 1] = y
    hist[k, H_XI + 2] = z
    return fx, fy, fz


@kernel
def rolling_none(hist, k, wx, wy, wz, fn_abs, kn_tan, mu_r, eta_r, r_roll, i_roll, dt):
    """No rolling resistance."""
    return 0.0, 0.0, 0.0


@kernel
def rolling_constant_torque(hist, k, wx, wy, wz, fn_abs, kn_tan, mu_r, eta_r, r_roll, i_roll, dt):
    """Type A (Ai et al. 2011): M = -mu_r |F_n| R_r w_r/|w_r| on i, capped at I_r |w_r| / dt
    so that one step cannot reverse the relative spin."""
    mag = math.sqrt(wx * wx + wy * wy + wz * wz)
    if mag == 0.0:
        return 0.0, 0.0, 0.0
    m = mu_r * fn_abs * r_roll
    cap = i_roll * mag / dt
    if m > cap:
        m = cap
    s = -m / mag
    return s * wx, s * wy, s * wz


@kernel
def rolling_elastic_plastic(hist, k, wx, wy, wz, fn_abs, kn_tan, mu_r, eta_r, r_roll, i_roll, dt):
    """Type C elastic-plastic spring-dashpot (Ai et al. 2011, EDEM Type C; physics §3.2).

    k_r = 2.25 k_n mu_r^2 R_r^2 with the tangent normal stiffness; the spring moment lives in
    ``hist[k, H_MR:H_MR+3]``.  ``(wx, wy, wz)`` is the relative rolling spin (tangent plane).
    """
    kr = 2.25 * kn_tan * mu_r * mu_r * r_roll * r_roll
    mx = hist[k, H_MR] - kr * wx * dt
    my = hist[k, H_MR + 1] - kr * wy * dt
    mz = hist[k, H_MR + 2] - kr * wz * dt
    mlim = mu_r * r_roll * fn_abs
    m2 = mx * mx + my * my + mz * mz
    full = m2 > mlim * mlim
    if full:
        s = mlim / math.sqrt(m2)
        mx *= s
        my *= s
        mz *= s
    hist[k, H_MR] = mx
    hist[k, H_MR + 1] = my
    hist[k, H_MR + 2] = mz
    if not full:
        cr = eta_r * 2.0 * math.sqrt(i_roll * kr)
        mx -= cr * wx
        my -= cr * wy
        mz -= cr * wz
    return mx, my, mz


@kernel
def project_rolling_history(hist, k, nx, ny, nz):
    """Keep the stored rolling moment in the current tangent plane with its magnitude."""
    mx, my, mz = hist[k, H_MR], hist[k, H_MR + 1], hist[k, H_MR + 2]
    old = mx * mx + my * my + mz * mz
    if old == 0.0:
        return
    d = mx * nx + my * ny + mz * nz
    mx -= d * nx
    my -= d * ny
    mz -= d * nz
    new = mx * mx + my * my + mz * mz
    s = math.sqrt(old / new) if new > 0.0 else 0.0
    hist[k, H_MR] = mx * s
    hist[k, H_MR + 1] = my * s
    hist[k, H_MR + 2] = mz * s


@kernel
def contact_response(
    normal_model, rolling_model, table, a, b, hist, k,
    nx, ny, nz, delta, r_eff, m_eff, i_roll,
    vrx, vry, vrz, wrx, wry, wrz, dt,
):  # fmt: skip
    """Full response of one contact with overlap ``delta > 0``.

    ``v_r`` is the relative surface velocity of i w.r.t. j at the contact point, ``w_r =
    w_i - w_j``.  Returns (F on i (3) [N], n x F_t (3) [N], rolling moment on i (3) [N m],
    F_n [N]).  The caller turns ``n x F_t`` into torques with each body's lever arm.
    """
    if hist[k, H_ACTIVE] == 0.0:
        hist[k, H_ACTIVE] = 1.0
    vn = vrx * nx + vry * ny + vrz * nz
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz
    zeta = table[a, b, P_DAMPING_RATIO]
    if normal_model == NORMAL_EEPA:
        f_el, f_d, kn_tan = eepa_normal(table, a, b, hist, k, delta, vn, r_eff, m_eff)
        if table[a, b, P_SLOPE_EXP] == 1.0:
            kt = table[a, b, P_TANGENTIAL_MULT] * eepa_k1(table, a, b, r_eff)
            gamma_t = 2.0 * zeta * math.sqrt(kt * m_eff)
        else:
            kt = table[a, b, P_TANGENTIAL_MULT] * 8.0 * table[a, b, P_EFF_SHEAR] * math.sqrt(
                r_eff * delta
            )
            gamma_t = 2.0 * SQRT_5_6 * zeta * math.sqrt(kt * m_eff)
    else:
        f_el, f_d, kn_tan, sq, gamma_n = hertz_normal(table, a, b, delta, vn, r_eff, m_eff)
        if delta > hist[k, H_DMAX]:
            hist[k, H_DMAX] = delta
        kt = 8.0 * table[a, b, P_EFF_SHEAR] * sq
        gamma_t = gamma_n * table[a, b, P_SHEAR_RATIO]  # 2 sqrt(5/6) zeta sqrt(S_t m*)
    fn = f_el + f_d
    ftx, fty, ftz = tangential_force(
        hist, k, nx, ny, nz, vtx, vty, vtz, kt, gamma_t,
        table[a, b, P_STATIC_FRICTION] * abs(fn), dt,
    )  # fmt: skip
    mx = 0.0
    my = 0.0
    mz = 0.0
    if rolling_model != ROLLING_NONE:
        wn = wrx * nx + wry * ny + wrz * nz
        wx = wrx - wn * nx
        wy = wry - wn * ny
        wz = wrz - wn * nz
        mu_r = table[a, b, P_ROLLING_FRICTION]
        eta_r = table[a, b, P_ROLLING_DAMPING]
        if rolling_model == ROLLING_CONSTANT_TORQUE:
            mx, my, mz = rolling_constant_torque(
                hist, k, wx, wy, wz, abs(f_el), kn_tan, mu_r, eta_r, r_eff, i_roll, dt
            )
        else:
            project_rolling_history(hist, k, nx, ny, nz)
            mx, my, mz = rolling_elastic_plastic(
                hist, k, wx, wy, wz, abs(f_el), kn_tan, mu_r, eta_r, r_eff, i_roll, dt
            )
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    return (
        fn * nx + ftx, fn * ny + fty, fn * nz + ftz,
        cx, cy, cz, mx, my, mz, fn,
    )  # fmt: skip


@kernel
def clear_history(hist, k):
    """Forget a contact that separated (all history reset, physics §1.4 item 6)."""
    for c in range(N_STATE):
        hist[k, c] = 0.0

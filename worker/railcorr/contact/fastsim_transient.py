"""Non-steady FASTSIM: Kalker's simplified theory with the traction state carried by the rail material.

Theory
------
In Kalker's simplified theory the elastic displacement difference of the two
surfaces at a point of the patch is ``u = L p`` (one flexibility L, as in
steady FASTSIM, :mod:`railcorr.contact.fastsim`). The slip of the wheel
surface against the rail surface at a rail material point is

    s = V w + Du/Dt,

with w the rigid creepage (``(xi - phi y, eta + phi x)``) and ``Du/Dt`` the
rate of change *following the material point* through the patch. Steady
FASTSIM sets ``du/dt = 0`` in the patch frame, so that ``Du/Dt = -V du/dx``
and the traction grows along each strip from the leading edge. The
non-steady theory (J. J. Kalker, *Three-dimensional elastic bodies in rolling
contact*, Kluwer 1990, ch. 3 on the simplified theory, where ``Du/Dt`` is
kept; the same idea underlies the transient FASTSIM of E. A. H. Vollebregt,
CONTACT user guide, and the brush model of tyre mechanics) keeps the time
derivative: where the particle adheres (``s = 0``),

    u(t + dt) = u(t) - w V dt        (the particle travels V dt through the patch),

and where ``|u| / L`` exceeds the traction bound ``mu p_z`` the particle
slips and ``u`` is clamped to the bound; the slip displacement of the step is
``u_new - u_trial``.

Discretisation
--------------
The state is held on *rail material points* (fixed to the rail, spaced
``dmat`` along x, one row per strip of FASTSIM's lateral division), not on a
grid moving with the patch: as the patch passes, points enter at the
leading edge with ``u = 0``, carry their ``u`` from step to step (no
interpolation, no numerical diffusion) and leave at the trailing edge, where
the elastic energy they still hold, ``|u|^2 / (2 L)``, is released by slip
(as in steady FASTSIM's ``release``). A point that entered during the step
travels only from the leading edge. The pressure is Kalker's parabolic one
at the points, scaled with each strip's exact integral so that it
integrates to N (the sum over the points would jump as points come and go). Under constant creepage and load
this is steady FASTSIM with the cells replaced by the points (the steady
force is reached within 1 % after the patch has been renewed once, tested);
after a creepage step the force builds up over about one patch length
(``2 a``) of rolling; under a harmonic creepage of angular frequency omega
the force lags and its amplitude falls with ``omega a / V`` (tested against
the closed-form solution of the linear theory).

Each point's state is kept in a ring buffer ``(ny, nbuf)`` indexed by
``k mod nbuf``, ``k`` the point's index along the rail (``x_k = x_ref + k
dmat``); ``klo[j] .. khi[j]`` are the points inside the patch after the last
committed step (empty: ``klo > khi``). Trial evaluations (the implicit
creepage iteration of the transient solver) write into ``*_new`` arrays;
:func:`commit` makes them the state.

Energy: the frictional work of a step at a point is ``-p_mean . (u_new -
u_trial)`` (J/m^2) with ``p_mean`` the mean of the tractions before and
after the step (as in steady FASTSIM, so that the sums telescope); over a
passage the frictional work equals the creep work ``-F . w V`` minus the
change of the elastic energy held in the patch (zero on average).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .fastsim import weighted_flexibility_m_per_pa


@numba.njit(cache=True)
def _empty(ux, klo, khi, klo_new, khi_new, dep_lo, dwork):
    ny, nbuf = ux.shape
    for j in range(ny):
        dep_lo[j] = klo[j]
        for k in range(klo[j], khi[j] + 1):
            dwork[j, k % nbuf] = 0.0
        klo_new[j] = khi[j] + 1
        khi_new[j] = khi[j]


@numba.njit(cache=True)
def transient_fastsim_kernel(xc, travel_m, dt, a_m, b_m, normal_n, mu, xi, eta, phi_per_m, g_pa, c11, c22, c23,
                             x_ref, dmat, ux, uy, klo, khi, ux_new, uy_new, klo_new, khi_new, dep_lo, dwork,
                             flex_per_a):
    """One step of the non-steady simplified theory (module docstring); nothing is committed.

    ``xc`` (m) is the patch centre on the rail after the step, ``travel_m``
    (m) the distance the patch moved over the rail during the step, ``dt``
    (s) its duration. Creepages ``xi``, ``eta`` (-) and spin ``phi_per_m``
    (1/m) as in :func:`railcorr.contact.fastsim.fastsim_kernel`. Writes the
    new state into ``ux_new, uy_new`` (m) and ``klo_new, khi_new``, and per
    point the frictional work of the step ``dwork`` (J/m^2) for the points
    ``dep_lo[j] .. khi_new[j]`` (those that left the patch in this step
    included: their released energy). Returns ``(Fx, Fy, frictional_power_w)``
    with the forces on the wheel (N).

    ``flex_per_a`` (1/Pa) > 0 fixes the flexibility at ``L = flex_per_a * a``
    (:func:`flexibility_per_semi_axis` of the run's operating point); 0 takes
    Kalker's creepage-weighted L of the current creepages, as steady FASTSIM.
    In the non-steady theory the state is the displacement u and p = u / L,
    so an L that follows the instantaneous creepage ratio would change every
    traction in the patch at once whenever the creepage passes through the
    spin's share (up to the 20 % between L1 and L3) and make the step's
    force jump: held fixed, L is the patch's elastic property it stands for.
    """
    ny, nbuf = ux.shape
    if normal_n <= 0.0 or a_m <= 0.0 or b_m <= 0.0:
        # loss of contact: every point leaves (the little energy it held is
        # not booked: without a patch there is no flexibility to release it by)
        _empty(ux, klo, khi, klo_new, khi_new, dep_lo, dwork)
        return 0.0, 0.0, 0.0
    if flex_per_a > 0.0:
        flex = flex_per_a * a_m
    else:
        flex = weighted_flexibility_m_per_pa(a_m, b_m, g_pa, c11, c22, c23, xi, eta, phi_per_m)
    dy = 2.0 * b_m / ny
    # Parabolic pressure, normalised with each strip's exact integral along x,
    # (4/3) h (1 - y^2/b^2): not with the sum over the points, which jumps
    # whenever a point enters or leaves and would make every slipping
    # traction ripple at V / dmat (aliased into the band by the sampling).
    total = 0.0
    for j in range(ny):
        y = -b_m + (j + 0.5) * dy
        rest = max(1.0 - (y / b_m) ** 2, 0.0)
        half = a_m * math.sqrt(rest)
        total += 4.0 / 3.0 * half * rest * dy
        lo = int(math.ceil((xc - half - x_ref) / dmat))
        hi = int(math.floor((xc + half - x_ref) / dmat))
        if hi - lo + 1 > nbuf - 8:
            raise ValueError("transient FASTSIM: the patch holds more points than the state buffer")
        klo_new[j] = lo
        khi_new[j] = hi
    if total <= 0.0:
        _empty(ux, klo, khi, klo_new, khi_new, dep_lo, dwork)
        return 0.0, 0.0, 0.0
    scale = normal_n / total
    fx = 0.0
    fy = 0.0
    work = 0.0
    for j in range(ny):
        y = -b_m + (j + 0.5) * dy
        half = a_m * math.sqrt(max(1.0 - (y / b_m) ** 2, 0.0))
        lo = klo_new[j]
        hi = khi_new[j]
        old_lo = klo[j]
        old_hi = khi[j]
        dep_lo[j] = old_lo if (old_lo <= old_hi and old_lo < lo) else lo
        # points that left the patch: their elastic energy is released by slip
        for k in range(old_lo, min(old_hi, lo - 1) + 1):
            r = k % nbuf
            e = (ux[j, r] ** 2 + uy[j, r] ** 2) / (2.0 * flex)
            dwork[j, r] = e
            work += e
        wx = xi - phi_per_m * y
        for k in range(lo, hi + 1):
            r = k % nbuf
            xp = x_ref + k * dmat - xc
            if old_lo <= k <= old_hi:
                u0x = ux[j, r]
                u0y = uy[j, r]
                dist = travel_m
            else:
                u0x = 0.0
                u0y = 0.0
                dist = min(travel_m, max(half - xp, 0.0))
            wy = eta + phi_per_m * (xp + 0.5 * dist)
            tx = u0x - wx * dist
            ty = u0y - wy * dist
            val = 1.0 - (xp / a_m) ** 2 - (y / b_m) ** 2
            bound = flex * mu * scale * val if val > 0.0 else 0.0
            mag = math.sqrt(tx * tx + ty * ty)
            if mag > bound:
                f = bound / mag if mag > 0.0 else 0.0
                nxv = tx * f
                nyv = ty * f
            else:
                nxv = tx
                nyv = ty
            ux_new[j, r] = nxv
            uy_new[j, r] = nyv
            # -p_mean . slip displacement, J/m^2
            e = -(0.5 * (u0x + nxv) * (nxv - tx) + 0.5 * (u0y + nyv) * (nyv - ty)) / flex
            dwork[j, r] = e
            work += e
            fx += nxv
            fy += nyv
    area = dmat * dy
    return fx * area / flex, fy * area / flex, work * area / dt


def flexibility_per_semi_axis(a_over_b: float, g_pa: float, c11: float, c22: float, c23: float, xi: float,
                              eta: float, phi_times_a: float) -> float:
    """Kalker's creepage-weighted flexibility L divided by a (1/Pa) at creepages (xi, eta) and spin phi.

    ``phi_times_a`` is phi * a (dimensionless): with c = sqrt(a b) the weights
    depend on a only through it, so L / a is fixed by the patch shape, the
    elastic constants and the creepages. All creepages zero gives L1 / a.
    """
    # L scales with a at a fixed shape: a unit semi-axis a with b = a / (a/b) gives L / a,
    # and phi per metre of that unit patch is phi * a.
    return float(weighted_flexibility_m_per_pa(1.0, 1.0 / a_over_b, g_pa, c11, c22, c23, xi, eta, phi_times_a))


@numba.njit(cache=True)
def commit(ux, uy, klo, khi, ux_new, uy_new, klo_new, khi_new):
    """Make the last evaluated step the state (only the points now in the patch are copied)."""
    ny, nbuf = ux.shape
    for j in range(ny):
        for k in range(klo_new[j], khi_new[j] + 1):
            r = k % nbuf
            ux[j, r] = ux_new[j, r]
            uy[j, r] = uy_new[j, r]
        klo[j] = klo_new[j]
        khi[j] = khi_new[j]


@numba.njit(cache=True)
def roll_kernel(x_m, travel_m, dt, normal_n, xi, phi_per_m, a1, b1, mu, g_pa, c11, c22, c23, x_ref, dmat,
                ux, uy, klo, khi, ux_new, uy_new, klo_new, khi_new, dep_lo, dwork, flex_per_a, fx_out):
    """Roll the patch through a sequence of steps (positions ``x_m``, travels, loads, creepages), committing each.

    Semi-axes from the load, ``a = a1 N^(1/3)``, ``b = b1 N^(1/3)`` (m);
    writes the longitudinal force of each step into ``fx_out`` (N).
    """
    for n in range(x_m.shape[0]):
        cube = max(normal_n[n], 0.0) ** (1.0 / 3.0)
        fx, _, _ = transient_fastsim_kernel(x_m[n], travel_m[n], dt, a1 * cube, b1 * cube, normal_n[n], mu, xi[n],
                                            0.0, phi_per_m[n], g_pa, c11, c22, c23, x_ref, dmat, ux, uy, klo, khi,
                                            ux_new, uy_new, klo_new, khi_new, dep_lo, dwork, flex_per_a)
        commit(ux, uy, klo, khi, ux_new, uy_new, klo_new, khi_new)
        fx_out[n] = fx


class TransientPatch:
    """The state of a non-steady FASTSIM patch and its work arrays (plain numpy, for the kernels).

    ``ny`` strips across the patch, rail material points every ``dmat_m``
    from ``x_ref_m``; ``max_half_length_m`` sizes the ring buffer (the
    largest semi-axis a the run may see, with margin).
    """

    def __init__(self, ny: int, dmat_m: float, x_ref_m: float, max_half_length_m: float, flex_per_a: float = 0.0):
        if dmat_m <= 0 or max_half_length_m <= 0:
            raise ValueError("dmat_m and max_half_length_m must be positive")
        nbuf = int(np.ceil(2.0 * max_half_length_m / dmat_m)) + 32
        self.ny = ny
        #: fixed flexibility L / a, 1/Pa (0: Kalker's weighted L of the current creepages)
        self.flex_per_a = float(flex_per_a)
        self.dmat_m = float(dmat_m)
        self.x_ref_m = float(x_ref_m)
        self.ux = np.zeros((ny, nbuf))
        self.uy = np.zeros((ny, nbuf))
        self.ux_new = np.zeros((ny, nbuf))
        self.uy_new = np.zeros((ny, nbuf))
        self.dwork = np.zeros((ny, nbuf))
        self.klo = np.zeros(ny, dtype=np.int64)
        self.khi = np.full(ny, -1, dtype=np.int64)
        self.klo_new = np.zeros(ny, dtype=np.int64)
        self.khi_new = np.full(ny, -1, dtype=np.int64)
        self.dep_lo = np.zeros(ny, dtype=np.int64)

    def step(self, xc_m, travel_m, dt_s, a_m, b_m, normal_n, mu, xi, eta, phi_per_m, g_pa, c11, c22, c23,
             commit_state: bool = True) -> tuple[float, float, float]:
        """One step (see :func:`transient_fastsim_kernel`); commits unless ``commit_state`` is False."""
        out = transient_fastsim_kernel(xc_m, travel_m, dt_s, a_m, b_m, normal_n, mu, xi, eta, phi_per_m, g_pa,
                                       c11, c22, c23, self.x_ref_m, self.dmat_m, self.ux, self.uy, self.klo,
                                       self.khi, self.ux_new, self.uy_new, self.klo_new, self.khi_new,
                                       self.dep_lo, self.dwork, self.flex_per_a)
        if commit_state:
            commit(self.ux, self.uy, self.klo, self.khi, self.ux_new, self.uy_new, self.klo_new, self.khi_new)
        return out

    def roll(self, x_m, travel_m, dt_s, normal_n, xi, phi_per_m, a1, b1, mu, g_pa, c11, c22, c23) -> np.ndarray:
        """Steps at positions ``x_m`` (arrays of one length; see :func:`roll_kernel`); Fx per step, N."""
        x_m = np.ascontiguousarray(x_m, dtype=float)
        out = np.zeros(x_m.shape[0])
        full = [np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), x_m.shape))
                for v in (travel_m, normal_n, xi, phi_per_m)]
        roll_kernel(x_m, full[0], float(dt_s), full[1], full[2], full[3], a1, b1, mu, g_pa, c11, c22, c23,
                    self.x_ref_m, self.dmat_m, self.ux, self.uy, self.klo, self.khi, self.ux_new, self.uy_new,
                    self.klo_new, self.khi_new, self.dep_lo, self.dwork, self.flex_per_a, out)
        return out

    def stored_energy_j(self, a_m: float, b_m: float, g_pa: float, c11: float) -> float:
        """Elastic energy held in the patch, sum |u|^2 / (2 L1) dA, J (pure longitudinal flexibility)."""
        l1 = 8.0 * a_m / (3.0 * g_pa * c11)
        dy = 2.0 * b_m / self.ny
        total = 0.0
        nbuf = self.ux.shape[1]
        for j in range(self.ny):
            ks = np.arange(self.klo[j], self.khi[j] + 1) % nbuf
            total += float(np.sum(self.ux[j, ks] ** 2 + self.uy[j, ks] ** 2))
        return total * self.dmat_m * dy / (2 * l1)

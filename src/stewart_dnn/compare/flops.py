"""The floating-point operations of one tick of each compared solver, counted from its
algorithm (:func:`tick_flops`): the matrix sizes of the tick's QP (``m`` task rows, ``k``
limit rows) and the Euler steps the tick took.

What is counted: the solver's part of a tick, from eq (23)'s matrices (``A1``, ``A2``,
``α``, ``B``, ``b``, ``Λ1``, ``Λ2``, ``π̇_r``) to ``τ`` and the KKT residuals of eq (24) its
stopping rule reads — not the assembly of those matrices (the Jacobian and the task rows,
the same for every solver). A multiply and an add are one flop each (a multiply-add two, a
product of an ``r × q`` and a ``q × c`` matrix ``2rqc``), a division or a square root one;
comparisons, clamps (the projections ``P_Ω``, ``g``) and copies none. A Cholesky factor of
order ``d`` counts its leading term ``d³/3``, a solve with it ``2d²`` (two triangular
solves), ``λ_max`` of a symmetric ``d × d`` matrix its Householder tridiagonalisation,
``4d³/3`` (the root on the tridiagonal, ``O(d)`` a Newton step, is left out). The counts
follow the kernels of ``_kernels/network.py``, ``neural.py`` and ``qp.py`` loop by loop;
the polish of eq (33) (a linear solve when the clamping pattern settles, not eq 33) is not
counted. The exact QP (daqp, an active-set method whose iterations the run does not
record) has no count.
"""

from __future__ import annotations

import math

#: Euler steps between two checks of a network's stopping rule (``controller.program``'s
#: ``I_CHECK``): a run of ``it`` steps checks ``⌈it / CHECK_EVERY⌉ + 1`` times.
CHECK_EVERY = 10
#: The methods counted here (a tick of the exact QP has no fixed count).
COUNTED = ("dnn", "pinv", "sliding_mode", "penalty", "kennedy_chua", "lvi", "sdnn")


def matvec(r: int, c: int) -> int:
    """An ``r × c`` matrix times a vector: ``2rc``."""
    return 2 * r * c


def gram(r: int, c: int) -> int:
    """``Z Zᵀ`` of an ``r × c`` ``Z``, its upper triangle and diagonal formed:
    ``r(r + 1)/2`` dot products of length ``c``."""
    return r * (r + 1) * c


def cholesky(d: int) -> float:
    """A Cholesky factor of order ``d``: ``d³/3``."""
    return d ** 3 / 3.0


def cho_solve(d: int) -> int:
    """A solve with a Cholesky factor of order ``d``: ``2d²``."""
    return 2 * d * d


def eigmax(d: int) -> float:
    """``λ_max`` of a symmetric ``d × d`` matrix: its tridiagonalisation, ``4d³/3``."""
    return 4.0 * d ** 3 / 3.0


def kkt(m: int, k: int) -> int:
    """The residuals of eq (24) at ``(π̇, τ, λ1, λ2, μ)`` (``_kkt_at_state_into``): (24a)
    ``Λ1(π̇ − π̇_r)`` (the difference taken in the loop: ``3·36``), ``A1ᵀλ1``, ``A2ᵀλ2``;
    (24b) ``Λ2τ``, ``Bᵀμ``; (24c) ``A1π̇``; (24d) ``A2π̇`` and ``λ2/ρ``; (23d) ``Bτ``; the
    complementarity products ``μ_i (Bτ − b)_i``."""
    return (108 + matvec(6, 6) + matvec(6, m) + matvec(6, 6) + matvec(6, k) + matvec(6, 6)
            + matvec(m, 6) + 2 * m + matvec(k, 6) + k)


def checks(steps: float) -> float:
    """The stopping rule's checks in a run of ``steps`` Euler steps (a mean: its ceiling
    taken as ``steps / CHECK_EVERY``)."""
    return steps / CHECK_EVERY + 1.0


def dnn_flops(m: int, k: int, steps: float) -> float:
    """Eq (33), one tick (``network_matrices_into``, ``tick_step_size``,
    ``equilibrium_into``): ``M = Z Zᵀ`` of eq (40) on its free ``(6 + m)``-square block, ``G``,
    the Gram blocks and ``c``; the step ``1/λ_max`` bracketed by two power steps and a
    Cholesky test on ``min(n, 12)``; each Euler step of eq (44) ``M x + c`` (``2n²``) and
    ``4n`` for the projection's step; each check the output ``π̇ = G x``, ``τ = A1 π̇`` and
    eq (24)."""
    nf, n = 6 + m, 6 + m + k
    d = min(n, 12)
    setup = (3 * matvec(nf, 21) + gram(nf, 6) + nf * (nf + 1) // 2 + matvec(36, 6)
             + matvec(6, 6) + matvec(m, 6) + m + 2 * (matvec(d, d) + 4 * d) + cholesky(d))
    check = matvec(6, n) + matvec(6, 6) + kkt(m, k)
    return setup + steps * step_flops("dnn", m, k) + checks(steps) * check


def penalty_gradient(m: int, k: int) -> int:
    """``∇E_σ`` of Sec. IV (``penalty_gradient_into``): the ``6 + m + k`` constraint
    residuals, their scaling by σ, then ``Λ1(π̇ − π̇_r)`` (``3·36``), ``A1ᵀ``, ``A2ᵀ``,
    ``Λ2τ`` and ``Bᵀ`` of the multipliers."""
    n = 6 + m + k
    return 12 * n + n + 108 + matvec(6, 6) + matvec(6, m) + matvec(6, 6) + matvec(6, k)


def penalty_flops(m: int, k: int, steps: float) -> float:
    """The penalty network (and Kennedy–Chua's, the same energy for eq 23), one tick
    (``penalty_step_size``, ``penalty_run_into``): ``H_σ = Q + σ CᵀC`` (three flops an
    entry and row of ``C``, the ``−I`` block of (23b) ``2·6`` a row more), its ``λ_max``;
    ``steps + 1`` gradients, ``24`` flops a step ``z ← z − s∇E``; eq (24) once at the end
    (its stopping rule ``‖∇E_σ‖∞`` compares only)."""
    setup = 6 * (3 * 36 + 2 * 12 + 1) + 3 * 36 * (m + k) + eigmax(12)
    return setup + (steps + 1) * penalty_gradient(m, k) + 24 * steps + kkt(m, k)


def lvi_map(m: int, k: int) -> int:
    """``H y + p`` of the LVI (``lvi_map_into``): the primal rows (``Λ1(π̇ − π̇_r)``,
    ``A1ᵀλ1``, ``A2ᵀλ2``; ``Λ2τ``, ``Bᵀμ`` and ``λ1``) and the ``6 + m + k`` constraint
    residuals."""
    return 6 * (18 + 12 + 2 * m) + 6 * (12 + 2 * k) + 12 * (6 + m + k)


def lvi_transpose(m: int, k: int) -> int:
    """``Hᵀ e`` (``_lvi_transpose_into``)."""
    return (6 * (12 + 12 + 2 * m) + 6 * (12 + 2 * k) + matvec(6, 6) + matvec(m, 6)
            + matvec(k, 6))


def lvi_flops(m: int, k: int, steps: float) -> float:
    """The LVI primal–dual network, one tick (``lvi_step_size``, ``lvi_run_into``): ``I + H``
    column by column (``n + 1`` maps, ``2`` flops an entry), ``(I + H)ᵀ(I + H)`` and its
    ``λ_max`` (``n = 18 + m + k``); each step a map, a transpose and ``6n``; each check
    eq (24)."""
    n = 18 + m + k
    setup = (n + 1) * lvi_map(m, k) + 2 * n * n + gram(n, n) + eigmax(n)
    return setup + steps * step_flops("lvi", m, k) + checks(steps) * kkt(m, k)


def sdnn_flops(m: int, k: int, steps: float) -> float:
    """Liu–Wang's simplified dual network, one tick (``sdnn_matrices_into``,
    ``sdnn_step_size``, ``sdnn_run_into``): the Cholesky factors of ``Λ1``, ``Λ2`` and of
    ``S = A Q⁻¹ Aᵀ`` (order ``6 + m``), ``Q⁻¹`` by twelve solves, ``A Q⁻¹`` and ``S``, a
    column of ``PE`` and ``Y`` per limit row (one solve with ``S`` each), ``s``, ``qs``,
    ``Ms = E PE`` and ``λ_max(Ms)``; each step ``Ms u + qs`` and ``4k``; each check the
    output ``x = PE u + s``, ``λ = ys + Y u`` and eq (24)."""
    ne = 6 + m
    setup = (2 * cholesky(6) + 12 * cho_solve(6) + 13 * ne * 12 + 13 * ne * ne + cholesky(ne)
             + k * (matvec(ne, 6) + cho_solve(ne) + 12 * (12 + 2 * ne))
             + matvec(ne, 6) + cho_solve(ne) + matvec(12, ne)
             + matvec(k, 6) + k * matvec(k, 6) + eigmax(k))
    check = matvec(12, k) + matvec(ne, k) + kkt(m, k)
    return setup + steps * step_flops("sdnn", m, k) + checks(steps) * check


def pinv_flops(m: int) -> float:
    """The weighted pseudo-inverse (``pinv_into``, Table I's baseline): ``W = Λ1 + A1ᵀΛ2A1``
    as its loops form it (three flops a term of the double sum), its Cholesky factor, ``W⁻¹
    A2ᵀ`` (``m`` solves), ``S = A2 W⁻¹ A2ᵀ`` and its factor, ``u = W⁻¹Λ1π̇_r``, the right
    side, ``λ2``, ``π̇``, ``τ = A1π̇`` and ``λ1 = −Λ2τ``."""
    return (36 * 36 * 3 + cholesky(6) + m * cho_solve(6) + m * matvec(m, 6) + cholesky(m)
            + matvec(6, 6) + cho_solve(6) + matvec(m, 6) + cho_solve(m) + matvec(6, m) + 6
            + matvec(6, 6) + matvec(6, 6))


def step_flops(method: str, m: int, k: int) -> float:
    """The flops of one Euler step of the network ``method`` (its stopping rule's checks
    not included): what :func:`tick_flops` adds a step."""
    if method == "dnn":
        return matvec(6 + m + k, 6 + m + k) + 4 * (6 + m + k)
    if method in ("penalty", "kennedy_chua"):
        return penalty_gradient(m, k) + 24
    if method == "lvi":
        return lvi_map(m, k) + lvi_transpose(m, k) + 6 * (18 + m + k)
    if method == "sdnn":
        return matvec(k, k) + 4 * k
    raise ValueError(f"method: expected one of dnn, penalty, kennedy_chua, lvi, sdnn, got "
                     f"{method!r}")


def tick_flops(method: str, m: int, k: int, steps: float = 0.0) -> float | None:
    """The flops of one tick of ``method`` on a QP of ``m`` task rows and ``k`` limit rows
    after ``steps`` Euler steps (a network's; a mean gives the mean tick, the checks as
    :func:`checks` counts them); ``None`` for the exact QP."""
    if not (math.isfinite(steps) and steps >= 0):
        raise ValueError(f"steps: expected a finite count ≥ 0, got {steps!r}")
    if method == "dnn":
        return dnn_flops(m, k, steps)
    if method in ("penalty", "kennedy_chua"):
        return penalty_flops(m, k, steps)
    if method == "lvi":
        return lvi_flops(m, k, steps)
    if method == "sdnn":
        return sdnn_flops(m, k, steps)
    if method in ("pinv", "sliding_mode"):  # the sliding mode's rates: the same solve
        return pinv_flops(m)
    if method == "exact":
        return None
    raise ValueError(f"method: expected one of exact, {', '.join(COUNTED)}, got {method!r}")

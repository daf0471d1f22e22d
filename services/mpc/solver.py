"""QP backends for min ½UᵀPU + qᵀU s.t. 0 ≤ U ≤ f_max, behind one interface.

Each backend is set up ONCE for the fixed dense upper-triangular sparsity of P (the condensed
Hessian is dense) and box bounds; per solve it takes a new q and, only when the kinematics moved
it, the two 4×4 blocks from which P is rebuilt (``CondensedModel.blocks``). Warm start uses the
previous solution. A backend never raises on a bad solve: it returns ``ok=False`` and the status.

* ``OsqpBackend``: OSQP 1.x, constraints A = I with l = 0, u = f_max. Polishing is off (it
  prints to stdout even with ``verbose=False``). ``update(Px=...)`` re-factorises the KKT matrix,
  so P is only sent when it changed.
* ``ProxsuiteBackend``: proxsuite's dense ProxQP with native box constraints (dense Cholesky, so
  a new P costs no sparse re-factorisation). It is solved once right after ``init`` (proxsuite
  0.8.0 crashes on ``update`` before a first ``solve`` when warm-starting from the last result).
* ``ActiveSetBackend``: the exact active-set method of ``services.mpc.active_set`` (primal-dual
  active set warm-started from the previous active set, monotone primal active-set fallback),
  on the dense P built when the blocks change. Its answers are verified KKT points, so
  ``settings.refine`` is not applied; only ``max_iter`` (linear solves per call) is used.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from services.mpc.model import CondensedModel
from services.mpc.refine import refine
from shared.config.mpc import MpcSolverConfig

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class QpResult:
    """One solve: the solution (clipped to the box), whether to trust it, and its cost."""

    u: FloatArray
    ok: bool
    status: str
    iterations: int
    solve_s: float


class QpBackend(ABC):
    """Box-constrained QP over the condensed thrust sequence of a ``CondensedModel``.

    With ``settings.refine`` every solver answer is finished by ``services.mpc.refine``: when
    the active set it implies passes the KKT check the result is the exact optimum (and is
    trusted even if the solver stopped at ``max_iter``); otherwise the solver's own answer and
    status stand.
    """

    def __init__(
        self,
        model: CondensedModel,
        upper_n: float,
        settings: MpcSolverConfig,
        initial_blocks: tuple[FloatArray, FloatArray],
    ) -> None:
        """Remember the problem shape and P; subclasses set up their solver."""
        self.model = model
        self.n = model.n_vars
        self.upper_n = upper_n
        self.upper = np.full(self.n, upper_n)
        self.lower = np.zeros(self.n)
        self.settings = settings
        self._blocks = initial_blocks
        self._p_dense: FloatArray | None = None
        self._p_buffer = np.empty((self.n, self.n))  # P is rewritten in place on each change

    @property
    def p_dense(self) -> FloatArray:
        """The current P as a dense array (built on first use after each change, into the same
        buffer: an array taken from here holds the P of the blocks set since)."""
        if self._p_dense is None:
            self._p_dense = self.model.hessian_dense(*self._blocks, out=self._p_buffer)
        return self._p_dense

    def set_hessian(self, w_theta: FloatArray, w_omega: FloatArray) -> None:
        """Replace P by the one built from these blocks (takes effect at the next solve)."""
        self._blocks, self._p_dense = (w_theta, w_omega), None

    @abstractmethod
    def solve(self, q: FloatArray) -> QpResult:
        """Solve with gradient ``q``, warm-started from the previous solution."""

    @abstractmethod
    def reset_warm_start(self) -> None:
        """Forget the previous solution (after a failure, a reset or a mode change)."""

    def _result(
        self, x: Any, q: FloatArray, *, status: str, ok: bool, iters: int, t0: float
    ) -> QpResult:
        u = np.asarray(x, dtype=np.float64)
        if u.shape != (self.n,) or not np.isfinite(u).all():
            return QpResult(u=np.zeros(self.n), ok=False, status=status, iterations=iters,
                            solve_s=time.perf_counter() - t0)  # fmt: skip
        u = np.clip(u, self.lower, self.upper)
        if self.settings.refine:
            exact, refined = refine(
                self.p_dense, q, u, self.upper_n, rounds=self.settings.refine_rounds
            )
            if refined:
                u, ok = exact, True
                status = status if status == "solved" else f"refined ({status})"
        return QpResult(
            u=u if ok else np.zeros(self.n), ok=ok, status=status, iterations=iters,
            solve_s=time.perf_counter() - t0,
        )  # fmt: skip


class OsqpBackend(QpBackend):
    """OSQP with a fixed dense upper-triangular P pattern and A = I."""

    def __init__(
        self,
        model: CondensedModel,
        upper_n: float,
        settings: MpcSolverConfig,
        initial_blocks: tuple[FloatArray, FloatArray],
    ) -> None:
        """Set up OSQP once with P from ``initial_blocks`` and q = 0."""
        # Imported here: osqp pulls in scipy.sparse (seconds of start-up on a loaded machine),
        # which the other backends do not need.
        import osqp  # noqa: PLC0415
        import scipy.sparse as sp  # noqa: PLC0415

        super().__init__(model, upper_n, settings, initial_blocks)
        px = model.hessian_upper_values(*initial_blocks)
        p = sp.csc_matrix((px, model.csc_indices, model.csc_indptr), shape=(self.n, self.n))
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=p,
            q=np.zeros(self.n),
            A=sp.identity(self.n, format="csc"),
            l=self.lower,
            u=self.upper,
            verbose=False,
            polishing=False,
            warm_starting=True,
            eps_abs=settings.eps_abs,
            eps_rel=settings.eps_rel,
            max_iter=settings.max_iter,
            check_termination=settings.check_termination,
            rho=settings.rho,
            adaptive_rho=settings.adaptive_rho,
        )
        # The pinned osqp==1.1.3 wrapper builds a SimpleNamespace of ~20 info fields on every
        # solve (~9 µs, a fifth of the budget); call its compiled solver object directly.
        self._ext = self._solver._solver
        self._pending_px: FloatArray | None = None

    def set_hessian(self, w_theta: FloatArray, w_omega: FloatArray) -> None:
        """Queue new ``Px`` values (same pattern); sent with the next ``q``."""
        super().set_hessian(w_theta, w_omega)
        self._pending_px = self.model.hessian_upper_values(w_theta, w_omega)

    def solve(self, q: FloatArray) -> QpResult:
        """Update q (and Px, which re-factorises) then solve; "solved [inaccurate]" is ok."""
        t0 = time.perf_counter()
        ext = self._ext
        try:
            ext.update_data_vec(q=q, l=None, u=None)
            if self._pending_px is not None:
                ext.update_data_mat(P_x=self._pending_px, P_i=None, A_x=None, A_i=None)
                self._pending_px = None
            ext.solve()
            info = ext.info
            status, iters, x = str(info.status), int(info.iter), ext.solution.x
        except Exception as err:  # a native error must not take the service down
            return self._result(
                np.zeros(self.n), q, status=f"error: {err}", ok=False, iters=0, t0=t0
            )
        ok = status in ("solved", "solved inaccurate")
        return self._result(x, q, status=status, ok=ok, iters=iters, t0=t0)

    def reset_warm_start(self) -> None:
        """Warm start from zero."""
        self._ext.warm_start(np.zeros(self.n), np.zeros(self.n))


class ProxsuiteBackend(QpBackend):
    """proxsuite dense ProxQP with box constraints and warm start from the previous result."""

    def __init__(
        self,
        model: CondensedModel,
        upper_n: float,
        settings: MpcSolverConfig,
        initial_blocks: tuple[FloatArray, FloatArray],
    ) -> None:
        """``init`` with P from ``initial_blocks`` and q = 0, then one ``solve`` (see module doc)."""
        import proxsuite  # type: ignore[import-untyped]  # noqa: PLC0415 (optional backend)

        super().__init__(model, upper_n, settings, initial_blocks)
        self._px = proxsuite.proxqp
        self._qp = self._px.dense.QP(self.n, 0, 0, True)
        s = self._qp.settings
        s.eps_abs, s.eps_rel = settings.eps_abs, settings.eps_rel
        s.max_iter, s.verbose = settings.max_iter, False
        s.initial_guess = self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qp.init(
            self.p_dense, np.zeros(self.n), None, None, None, None, None, self.lower, self.upper
        )
        self._qp.solve()
        self._pending_p: FloatArray | None = None
        self._cold = False

    def set_hessian(self, w_theta: FloatArray, w_omega: FloatArray) -> None:
        """Queue a new dense P; sent with the next ``g``."""
        super().set_hessian(w_theta, w_omega)
        self._pending_p = self.p_dense

    def solve(self, q: FloatArray) -> QpResult:
        """``update(H?, g)`` then ``solve``; status PROXQP_SOLVED is ok."""
        t0 = time.perf_counter()
        try:
            if self._pending_p is not None:
                self._qp.update(H=self._pending_p, g=q, update_preconditioner=False)
                self._pending_p = None
            else:
                self._qp.update(g=q, update_preconditioner=False)
            if self._cold:
                self._qp.settings.initial_guess = self._px.InitialGuess.NO_INITIAL_GUESS
            self._qp.solve()
            if self._cold:
                self._qp.settings.initial_guess = (
                    self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                )
                self._cold = False
        except Exception as err:
            return self._result(
                np.zeros(self.n), q, status=f"error: {err}", ok=False, iters=0, t0=t0
            )
        info = self._qp.results.info
        name = str(info.status).rsplit(".", 1)[-1]
        ok = name == "PROXQP_SOLVED"
        status = "solved" if ok else name.lower()
        return self._result(
            self._qp.results.x, q, status=status, ok=ok, iters=int(info.iter), t0=t0
        )

    def reset_warm_start(self) -> None:
        """Solve the next problem from a cold start, then warm again."""
        self._cold = True


class ActiveSetBackend(QpBackend):
    """Exact primal-dual active set (``services.mpc.active_set``), warm-started from the last
    active set; P is built densely in ``set_hessian`` (as for proxsuite), not in ``solve``."""

    def __init__(
        self,
        model: CondensedModel,
        upper_n: float,
        settings: MpcSolverConfig,
        initial_blocks: tuple[FloatArray, FloatArray],
    ) -> None:
        """Set up the solver with P from ``initial_blocks`` and a cold start."""
        # Imported here: scipy.linalg (LAPACK's dposv) costs start-up the other backends skip.
        from services.mpc.active_set import BoxQpSolver  # noqa: PLC0415

        super().__init__(model, upper_n, settings, initial_blocks)
        self._solver = BoxQpSolver(self.n, upper_n, max_iter=settings.max_iter)
        self._solver.set_p(self.p_dense)

    def set_hessian(self, w_theta: FloatArray, w_omega: FloatArray) -> None:
        """Build the new dense P now; the active set carries over as the warm start."""
        super().set_hessian(w_theta, w_omega)
        self._solver.set_p(self.p_dense)

    def solve(self, q: FloatArray) -> QpResult:
        """Solve exactly; ``ok`` only for a verified KKT point (x = 0 otherwise)."""
        t0 = time.perf_counter()
        try:
            res = self._solver.solve(q)
        except Exception as err:  # never expected; a bug must not take the service down
            self._solver.reset()
            return QpResult(u=np.zeros(self.n), ok=False, status=f"error: {err}", iterations=0,
                            solve_s=time.perf_counter() - t0)  # fmt: skip
        return QpResult(
            u=res.x, ok=res.ok, status=res.status, iterations=res.iterations,
            solve_s=time.perf_counter() - t0,
        )  # fmt: skip

    def reset_warm_start(self) -> None:
        """Start the next solve with every entry free."""
        self._solver.reset()


def make_backend(
    model: CondensedModel,
    upper_n: float,
    settings: MpcSolverConfig,
    initial_blocks: tuple[FloatArray, FloatArray],
) -> QpBackend:
    """The backend ``settings.backend`` names."""
    if settings.backend == "proxsuite":
        return ProxsuiteBackend(model, upper_n, settings, initial_blocks)
    if settings.backend == "active_set":
        return ActiveSetBackend(model, upper_n, settings, initial_blocks)
    return OsqpBackend(model, upper_n, settings, initial_blocks)

"""The ``banded`` backend: the gait NLP in B-spline form, solved by a banded interior point.

With the CoM height prescribed (``constraints.com_height`` on, ``D`` a parameter) the gait
NLP is exactly a problem over the horizontal CoM spline alone:

- the shooting gaps (``integrator``) hold by construction: a uniform cubic B-spline is the
  triple integrator with the jerk held over each interval (:mod:`optgait.nlp.bspline`);
- the heights (``com_height``) hold by construction: the NLP prescribes the vertical state
  at every node, that of the spline through the heights whose two free end conditions the
  boundary settles (:mod:`optgait.nlp.constraints.com_height`), and the spline form takes it
  as it is;
- the ZMP relation (``dynamics``) defines the ZMP, ``p = c_xy - c_z c_xy'' / (g + c_z'')``.

What remains are the families' inequality rows at each node, each reading the node's window
of four control points, and the few linear boundary rows: the form
:mod:`optgait.nlp.interior_point` solves with one banded factorisation per iteration
(of the Newton matrix, or on fine grids of its form with the jerk rows kept apart; see
:data:`AUGMENT_RATIO`).
The rows and the cost are the NLP's own per-node functions
(:class:`optgait.nlp.derivatives.Block`), composed with the spline's node map, so the two
backends solve one formulation and their optima agree to the solver tolerance (tested).

The result reads like Ipopt's, with the
constraint multipliers in the NLP's row order; rows that hold by construction (gaps, ZMP
relation, heights) carry a zero multiplier.

On fine grids the solve starts from the same problem solved on a coarse grid
(``solver.coarse_dt``, :func:`_coarse_start`), not from the closed-form guess. The NLP is not
convex (the stability circle's reach and hip rows), and which of its nearby local optima a
solve reaches depends on the start and even on rounding (on the seed 002 walk at 1 ms the
objectives from different starts differ by about 1e-3 relative: benchmarks/README.md,
"Measurements behind the solver constants").
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from optgait import __version__
from optgait.errors import OutputError, ProblemError, SolveError
from optgait.io import atomic_file
from optgait.nlp import bspline, compiled, interior_point, kernels, start_projection
from optgait.nlp.build import Nlp, build_nlp, structure_settings
from optgait.nlp.compiled import NodeLoop, compile_library, library_loops
from optgait.nlp.constraints.com_height import SHAPE_PARAMS
from optgait.nlp.result import SolverCache, SolverResult
from optgait.problem import banded_unsupported, validate

Array = NDArray[np.float64]

IMPLIED = ("integrator", "dynamics", "com_height")
"""Families the spline form satisfies by construction."""

AUGMENT_RATIO = 1e13
"""The jerk rows are factorised apart (banded LDL^T of the augmented matrix) when their
stiffness, 2 w_jerk / h^5 |S|^2, exceeds this times the ZMP tracking curvature w_zmp h; else
the Newton matrix is folded and factorised by banded Cholesky, which is faster. The ratio
is roughly the folded matrix's condition number, below which Cholesky still reaches the
optimum (benchmarks/README.md, "Measurements behind the solver constants")."""


CSE = {"cse": True}
"""Options of the node functions (:meth:`BandedForm.create`)."""


def _spline_basis(nb: int, slack: bool) -> tuple[Array, int]:
    """``B`` (U, L) with ``u = D(h) B y``: a node's spline states from its window ``y``.

    ``u`` is ``[c_x, v_x, a_x, j_x, c_y, v_y, a_y, j_y]`` (and the node's ZMP slack) and
    ``D(h) = diag(1, 1/h, 1/h^2, 1/h^3, ...)`` (:func:`_spline_scale`): ``B`` is the spline's
    node map at h = 1 (:func:`optgait.nlp.bspline.node_weights`). Returns ``B`` and U.
    """
    weights = bspline.node_weights(1.0)
    size = 8 + (1 if slack else 0)
    basis = np.zeros((size, bspline.WINDOW * nb))
    for axis in range(2):
        for point in range(bspline.WINDOW):
            basis[4 * axis:4 * axis + 4, point * nb + axis] = weights[:, point]
    if slack:
        basis[8, nb + 2] = 1.0  # the slack of the node's own control point P_k
    return basis, size


def _spline_scale(h: ca.SX, slack: bool) -> ca.SX:
    """The diagonal of ``D(h)`` (see :func:`_spline_basis`)."""
    powers: list[Any] = [1.0, 1.0 / h, 1.0 / h**2, 1.0 / h**3]
    return ca.vertcat(*powers, *powers, *([1.0] if slack else []))


def _node_state(layout: Any, u: ca.SX, zn: ca.SX, zg: ca.SX, slack: bool) -> ca.SX:
    """The NLP's stage vector at a node from its spline states ``u`` and heights ``zn``.

    ``u`` as :func:`_spline_basis` orders it; ``zn`` the prescribed vertical state.
    """
    gravity = zg[layout.global_params["gravity"].start]
    cx, vx, ax, jx, cy, vy, ay, jy = (u[i] for i in range(8))
    x = ca.SX.zeros(layout.stage.size)
    x[layout.stage["com"]] = ca.vertcat(cx, cy, zn[0])
    x[layout.stage["com_vel"]] = ca.vertcat(vx, vy, zn[1])
    x[layout.stage["com_acc"]] = ca.vertcat(ax, ay, zn[2])
    x[layout.stage["jerk"]] = ca.vertcat(jx, jy, zn[3])
    ratio = zn[0] / (gravity + zn[2])
    x[layout.stage["zmp"]] = ca.vertcat(cx - ratio * ax, cy - ratio * ay)
    if slack:
        x[layout.stage["zmp_slack"]] = u[8]
    return x


@dataclass(frozen=True)
class BandedForm:
    """The spline form of one NLP structure: node functions and where their rows go."""

    nb: int
    """Variables per control point: x, y (and the node's ZMP slack)."""
    slack: bool
    compiled: bool
    """The node functions run compiled (:mod:`optgait.nlp.compiled`), not interpreted."""
    values: ca.Function
    """(window, q, zn, zg) -> (node cost, node rows), for one node."""
    derivatives: ca.Function
    """(window, q, zn, zg, lam, sigma) -> for one node, the fields of
    :class:`optgait.nlp.interior_point.Evaluation` in order."""
    columns: tuple[tuple[int, int, int], ...]
    """(index in ``nlp.blocks``, first column, rows) of each family's rows in the node rows;
    index -1 is the ZMP slack's bound."""
    boundary: ca.Function | None
    """(window_0, q_0, zn_0, window_last, q_last, zn_last, zg) -> boundary residuals."""
    n_rows: int
    loops: tuple[NodeLoop, NodeLoop] | None = None
    """``values`` and ``derivatives`` as C loops over the nodes (compiled forms; None
    otherwise or where the library does not load them), which the evaluator prefers to
    CasADi's ``map``."""
    _maps: dict[int, tuple[ca.Function, ca.Function]] = field(
        default_factory=dict, compare=False, repr=False)

    def mapped(self, chunk: int) -> tuple[ca.Function, ca.Function]:
        """``values`` and ``derivatives`` mapped over ``chunk`` nodes (made once per size)."""
        with _forms_lock:
            if chunk not in self._maps:
                self._maps[chunk] = (self.values.map(chunk, "serial"),
                                     self.derivatives.map(chunk, "serial"))
            return self._maps[chunk]

    @staticmethod
    def create(nlp: Nlp) -> BandedForm:
        """Node functions of ``nlp``'s families composed with the spline's node map.

        A compiled form is kept on disk beside its library (:class:`_StoredForm`) and loaded
        from there by later processes, without making the functions again.
        """
        store = _StoredForm.of(nlp) if nlp.problem.solver.compile else None
        form = None if store is None else store.load()
        if form is not None:
            kernels.available()
            return form
        return BandedForm._make(nlp, store)

    @staticmethod
    def _make(nlp: Nlp, store: _StoredForm | None) -> BandedForm:
        """:meth:`create` without a stored form (``store``: where to keep the one made)."""
        layout = nlp.layout
        slack = "zmp_slack" in layout.stage
        nb = 3 if slack else 2
        width = bspline.WINDOW * nb
        y = ca.SX.sym("y", width)
        q = ca.SX.sym("q", layout.node_params.size)
        zn = ca.SX.sym("zn", 4)
        zg = ca.SX.sym("zg", layout.global_params.size)
        basis, n_states = _spline_basis(nb, slack)
        scale = _spline_scale(zg[layout.global_params["h"].start], slack)
        spline = ca.DM(ca.sparsify(ca.DM(basis)))

        def states(window: ca.SX) -> ca.SX:
            return scale * ca.mtimes(spline, window)

        # The families read the node's spline states u = D B y, not the window itself: their
        # derivatives in u are sparse (each row reads a position, an acceleration or both),
        # and the chain rule through the constant B costs a fraction of differentiating in y
        # (the Newton block J^T diag(sigma) J, dense in y, was four fifths of the work).
        u = ca.SX.sym("u", n_states)
        x = _node_state(layout, u, zn, zg, slack)
        # The same node without horizontal jerk: the cost's jerk term, w_jerk h |jerk|^2, is
        # factorised apart (the solver's stiff rows), so it is left out of the Newton blocks.
        x_smooth = ca.SX(x)
        x_smooth[layout.stage["jerk"].start:layout.stage["jerk"].start + 2] = 0.0
        rows: list[ca.SX] = []
        columns = []
        cost = None
        boundary = None
        col = 0
        for index, block in enumerate(nlp.blocks):
            if block.name in IMPLIED:
                continue
            if block.name == "boundary":
                y1, q1, zn1 = ca.SX.sym("y1", width), ca.SX.sym("q1", q.shape[0]), ca.SX.sym(
                    "zn1", 4)
                x0 = _node_state(layout, states(y), zn, zg, slack)
                x1 = _node_state(layout, states(y1), zn1, zg, slack)
                boundary = ca.Function("boundary", [y, q, zn, y1, q1, zn1, zg],
                                       [block.fun(x0, q, zg, x1, q1)])
                continue
            value = block.fun(x, q, zg, x, q)
            if block.row_offset is None:
                cost = value
                cost_smooth = block.fun(x_smooth, q, zg, x_smooth, q)
                continue
            rows.append(value)
            columns.append((index, col, block.m))
            col += block.m
        if slack:
            rows.append(x[layout.stage["zmp_slack"]])
            columns.append((-1, col, 1))
            col += 1
        if cost is None:  # pragma: no cover - build_nlp always adds the cost
            raise SolveError("the NLP has no cost block")
        r = ca.vertcat(*rows)
        lam = ca.SX.sym("lam", col)
        sigma = ca.SX.sym("sigma", col)
        # In u (sparse), then to y by the chain rule: J_y = J_u D B, g_y = B^T D g_u,
        # K_y = B^T D K_u D B.
        jac_u = ca.jacobian(r, u)
        grad_u = ca.gradient(cost - ca.dot(lam, r), u)
        hess_u, _ = ca.hessian(cost_smooth - ca.dot(lam, r), u)
        jac_d = ca.mtimes(jac_u, ca.diag(scale))
        k_d = ca.mtimes(ca.diag(scale), ca.mtimes(
            hess_u + ca.mtimes(jac_u.T, ca.mtimes(ca.diag(sigma), jac_u)), ca.diag(scale)))
        jac = ca.densify(ca.mtimes(jac_d, spline))
        grad_l = ca.densify(ca.mtimes(spline.T, scale * grad_u))
        k_y = ca.mtimes(spline.T, ca.mtimes(k_d, spline))
        # The upper triangle only (row by row).
        newton = ca.densify(ca.vertcat(*[k_y[i, j] for i in range(width)
                                         for j in range(i, width)]))
        in_u = ca.Function("in_u", [u, q, zn, zg, lam, sigma],
                           [ca.densify(cost), ca.densify(r), ca.vec(jac), grad_l, newton,
                            ca.densify(cost_smooth)])
        cost_y, r_y, jac_y, grad_y, newton_y, smooth_y = in_u(states(y), q, zn, zg, lam, sigma)
        # Common subexpressions computed once (CasADi's cse: structurally equal nodes merged,
        # the same operations on the same operands, so the same values to the bit): 29 %
        # fewer instructions in the derivatives of the seed 002 walk.
        values = ca.Function("optgait_node_values", [y, q, zn, zg], [cost_y, r_y], CSE)
        derivatives = ca.Function("optgait_node_derivatives", [y, q, zn, zg, lam, sigma],
                                  [cost_y, r_y, jac_y, grad_y, newton_y], CSE)
        _check_jerk_term(layout, cost_y, smooth_y, [y, q, zn, zg], nb)
        library = None
        loops = None
        if nlp.problem.solver.compile:
            symbolic = [values, derivatives]
            (values, derivatives), library = compile_library(symbolic, LIBRARY)
            found = None if library is None else library_loops(library, symbolic)
            loops = None if found is None else (found[0], found[1])
            kernels.available()  # the solver's kernels built or loaded now, in the set-up
        form = BandedForm(nb=nb, slack=slack, compiled=library is not None, loops=loops,
                          values=values, derivatives=derivatives,
                          columns=tuple(columns), boundary=boundary, n_rows=col)
        if store is not None and library is not None and loops is not None:
            store.save(form, library)
        return form


LIBRARY = "optgait_banded"
"""Name of the node functions' compiled library (:mod:`optgait.nlp.compiled`)."""

STORE_FORMAT = 1
"""Version of the stored form's file (:class:`_StoredForm`), part of its key."""


@dataclass(frozen=True)
class _StoredForm:
    """A compiled :class:`BandedForm` kept on disk, so that a new process loads it.

    Making the form (the symbolic node functions, their derivatives, the hash of the
    library's functions) is most of a first solve's set-up; the form is a function of what
    the key hashes: the NLP's node functions (serialised) and their layout, CasADi's and
    optgait's versions, the compiler and the source of the modules that make the form from
    them. The file names the library, itself named by the hash of its functions, so a file
    never points at another library than the one its form was made with. What was checked
    when the form was made (the cost's jerk term) holds for the form loaded.
    """

    path: Path

    @staticmethod
    def of(nlp: Nlp) -> _StoredForm | None:
        """Where ``nlp``'s form is kept; None without a compiler or a cache directory."""
        cc, root = compiled.compiler(), compiled.cache_dir()
        if cc is None or root is None:
            return None
        layout = nlp.layout
        try:
            sources = [Path(module.__file__ or "").read_bytes().decode()
                       for module in (sys.modules[__name__], bspline, compiled)]
        except OSError:  # e.g. imported from a zip: no source to key on
            return None
        parts = [str(STORE_FORMAT), __version__, ca.CasadiMeta.version(), *cc,
                 *compiled.FLAGS, repr(sorted(compiled.CODEGEN.items())), repr(CSE),
                 *sources, repr(form_key(nlp)), repr(list(layout.stage.blocks.values())),
                 repr(list(layout.node_params.blocks.values())),
                 repr(list(layout.global_params.blocks.values())),
                 *(f"{b.name} {b.m} {b.row_offset is None} {b.fun.serialize()}"
                   for b in nlp.blocks)]
        key = hashlib.sha256("\n".join(parts).encode()).hexdigest()
        return _StoredForm(root / "compiled" / f"{LIBRARY}_form_{key[:20]}.json")

    def load(self) -> BandedForm | None:
        """The stored form; None where there is none or it (or its library) does not load."""
        try:
            data = json.loads(self.path.read_text())
            if Path(data["library"]).name != data["library"]:
                return None  # a library beside the file only
            library = self.path.parent / data["library"]
            values, derivatives = compiled.load_functions(library, data["functions"])
            loops = compiled.library_loops(library, [values, derivatives])
            if loops is None:
                return None
            boundary = (None if data["boundary"] is None
                        else ca.Function.deserialize(data["boundary"]))
            return BandedForm(nb=data["nb"], slack=data["slack"], compiled=True,
                              loops=(loops[0], loops[1]), values=values,
                              derivatives=derivatives,
                              columns=tuple(tuple(c) for c in data["columns"]),
                              boundary=boundary, n_rows=data["n_rows"])
        except (OSError, RuntimeError, ValueError, KeyError, TypeError):
            return None  # made again (and stored again) by the caller

    def save(self, form: BandedForm, library: Path) -> None:
        """Keep ``form`` (compiled, from ``library``), written atomically; best effort."""
        data = {"library": library.name,
                "functions": [form.values.name(), form.derivatives.name()],
                "nb": form.nb, "slack": form.slack, "n_rows": form.n_rows,
                "columns": [list(c) for c in form.columns],
                "boundary": None if form.boundary is None else form.boundary.serialize()}
        try:  # (a reader sees the whole file or none)
            atomic_file(self.path, json.dumps(data))
        except OutputError:  # a form not kept is made again by the next process
            pass


def _jerk_rows(nb: int) -> Array:
    """Rows (2, L) giving the horizontal jerk of a node times h^3 from its window."""
    rows = np.zeros((2, bspline.WINDOW * nb))
    weights = bspline.node_weights(1.0)[3]
    for axis in range(2):
        rows[axis, axis::nb] = weights
    return rows


def _spread(n: int, start: int = 0) -> Array:
    """``n`` pseudo-random numbers in [0, 1), the same every time.

    SplitMix64 (Steele, Lea and Flood 2014) of the counters ``start + 1 ..``, without NumPy's
    random module, whose import the start-up would pay. A regular sequence would not do: the
    second differences of a Weyl sequence vanish, so rows reading them would seem constant
    (it changed which rows the seed 002 walk at 1 ms kept, and its iterations).
    """
    z = (np.arange(n, dtype=np.uint64) + np.uint64(start + 1)) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)  # (wrapping products)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) * 2.0**-53


def _check_jerk_term(layout: Any, cost: ca.SX, cost_smooth: ca.SX, inputs: list[ca.SX],
                     nb: int) -> None:
    """Check that the cost less its jerk-free part is w_jerk h |jerk_xy|^2.

    The solver's stiff rows stand for that term; it is checked at three scattered inputs.
    """
    zg = inputs[3]
    h = zg[layout.global_params["h"].start]
    w = zg[layout.global_params["w_jerk"].start]
    jerk = ca.mtimes(ca.DM(_jerk_rows(nb)), inputs[0]) / h**3
    fun = ca.Function("jerk_check", inputs, [cost - cost_smooth - h * w * ca.sumsqr(jerk)])
    sizes = [v.shape[0] for v in inputs]
    for trial in range(3):
        args = np.split(0.5 + _spread(sum(sizes), trial * sum(sizes)), np.cumsum(sizes)[:-1])
        if abs(float(fun(*args))) > 1e-9 * (1.0 + abs(float(ca.Function(
                "c", inputs, [cost])(*args)))):
            raise SolveError("solver.name = 'banded': the cost's jerk term is not "
                             "w_jerk h |jerk|^2 (optgait.nlp.objective changed?)")


CHUNK = 256
"""Nodes per call of the mapped node functions. CasADi's ``Function.map`` costs time
linear in the number of copies (0.13 s for 16,000 nodes, where the whole solve's
evaluations take 0.5 s), so one map of this many nodes is called over the grid in chunks."""


class _Evaluator:
    """Calls the node functions on NumPy arrays without copies.

    Compiled, by the library's loops over all nodes (:class:`optgait.nlp.compiled.NodeLoop`);
    interpreted, by CasADi's buffers of mapped functions, in chunks of equal size, at most
    :data:`CHUNK` nodes, the arrays padded to whole chunks (fewer padding nodes than chunks):
    the padding nodes take the last node's parameters, zero windows and zero multipliers,
    and their outputs are never read.
    """

    def __init__(self, form: BandedForm, q: Array, zn: Array, zg: Array, n: int) -> None:
        self.n, self.m, self.width = n, form.n_rows, bspline.WINDOW * form.nb
        width, m = self.width, self.m
        # The compiled loops take every node in one call; CasADi's maps take chunks.
        chunks = 1 if form.loops is not None else -(-n // CHUNK)
        chunk = -(-n // chunks)
        pad = chunks * chunk

        def padded(rows: Array) -> Array:
            out = np.empty((pad, *rows.shape[1:]))
            out[:n] = rows
            out[n:] = rows[-1]
            return out

        self.q, self.zn = padded(np.asarray(q, float)), padded(np.asarray(zn, float))
        self.zg = padded(np.broadcast_to(zg, (n, len(zg))))
        self.windows = padded(np.zeros((n, width)))
        self.lam, self.sigma = np.zeros((pad, m)), np.zeros((pad, m))
        self.f, self.r = np.zeros(pad), np.zeros((pad, m))
        self.outputs = [np.zeros(pad), np.zeros((pad, m)), np.zeros((pad, width, m)),
                        np.zeros((pad, width)), np.zeros((pad, width * (width + 1) // 2))]
        self.values_calls: list[Any] = []
        self.derivs_calls: list[Any] = []
        self._buffers: list[Any] = []
        if form.loops is not None:
            common = [self.windows, self.q, self.zn, self.zg]
            flat = [out.reshape(pad, -1) for out in self.outputs]
            self.values_calls.append(form.loops[0].bind(
                common, [self.f.reshape(pad, 1), self.r], n))
            self.derivs_calls.append(form.loops[1].bind(
                [*common, self.lam, self.sigma], flat, n))
        else:
            self._map_buffers(form, chunks, chunk)
        self.fold_stiff: Array | None = None
        """The stiff rows' term ``w_k S^T S`` in the Newton blocks' layout (N, L (L + 1) / 2),
        added back to them on the Cholesky path."""

    def _map_buffers(self, form: BandedForm, chunks: int, chunk: int) -> None:
        """CasADi's mapped functions, one pair of buffers per chunk of nodes."""
        values, derivatives = form.mapped(chunk)
        # CasADi's buffers read and write the arrays in place (its type stubs do not know
        # the memoryview form, hence Any).
        buf: Any
        for c in range(chunks):
            part = slice(c * chunk, (c + 1) * chunk)
            common = (self.windows, self.q, self.zn, self.zg)
            buf, call = values.buffer()
            for index, array in enumerate(common):
                buf.set_arg(index, array[part].data)
            buf.set_res(0, self.f[part].data)
            buf.set_res(1, self.r[part].data)
            self._buffers.append(buf)
            self.values_calls.append(call)
            buf, call = derivatives.buffer()
            for index, array in enumerate((*common, self.lam, self.sigma)):
                buf.set_arg(index, array[part].data)
            for index, array in enumerate(self.outputs):
                buf.set_res(index, array[part].data)
            self._buffers.append(buf)
            self.derivs_calls.append(call)

    def values(self, windows: Array) -> tuple[Array, Array]:
        """Node costs and rows (copies)."""
        self.windows[:self.n] = windows
        for call in self.values_calls:
            call()
        return self.f[:self.n].copy(), self.r[:self.n].copy()

    def derivatives(self, windows: Array, lam: Array,
                    sigma: Array) -> interior_point.Evaluation:
        """Values and derivatives (see :class:`optgait.nlp.interior_point.Evaluation`).

        They are in buffers that the next call overwrites.
        """
        n = self.n
        self.windows[:n] = windows
        self.lam[:n] = lam
        self.sigma[:n] = sigma
        for call in self.derivs_calls:
            call()
        f, r, jac, grad, newton = (array[:n] for array in self.outputs)
        if self.fold_stiff is not None:
            newton = newton + self.fold_stiff
        return interior_point.Evaluation(f=f, r=r, jac=jac.transpose(0, 2, 1),
                                         grad_lagrangian=grad, newton=newton)


def _heights(nlp: Nlp) -> Array:
    """Prescribed height, vertical velocity, acceleration and jerk at the nodes (N, 4)."""
    layout, p = nlp.layout, nlp.p_value
    h = float(layout.global_param(p, "h"))
    node = layout.node_param_matrix(p)
    d = float(layout.global_param(p, "D"))
    # the NLP's com_height rows: the state of the height spline, D times the shape's
    cz, vz, az = (node[layout.node_params[name]][0] * d for name in SHAPE_PARAMS)
    cz = cz + float(layout.global_param(p, "com_height"))
    jz = np.zeros_like(az)
    jz[:-1] = np.diff(az) / h  # the integrator's vertical acceleration row
    return np.column_stack([cz, vz, az, jz])


@dataclass(frozen=True)
class _Instance:
    """One NLP's numbers in the spline form."""

    problem: interior_point.WindowProblem
    evaluator: _Evaluator
    heights: Array
    y0: Array
    boundary_rows: NDArray[np.int_]
    """Rows of ``g`` behind the equalities ``A y = b``."""


def _horizontal_spline(layout: Any, stage: Array, h: float) -> Array:
    """Control points (n + 3, 2) of the horizontal CoM of a stage matrix.

    Through its positions, with its end velocities (:func:`optgait.nlp.bspline.fit`).
    """
    return bspline.fit(stage[layout.stage["com"]][:2].T, stage[layout.stage["com_vel"]][:2].T,
                       h)


def _instance(nlp: Nlp, form: BandedForm, w0: Array, start: Array | None = None) -> _Instance:
    """The spline form's numbers.

    The initial spline is fitted to ``w0``, or is ``start``'s control points (n + 3, nb).
    """
    layout, n, nb = nlp.layout, nlp.layout.n, form.nb
    p = nlp.p_value
    q = layout.node_param_matrix(p).T  # (N, nq)
    zg = p[layout.node_params.size * n:]
    heights = _heights(nlp)
    evaluator = _Evaluator(form, q, heights, zg, n)
    structure = interior_point.WindowStructure(n, nb)
    h = float(layout.global_param(p, "h"))

    if start is not None:
        y0 = start.ravel()
    else:
        stage = layout.stage_matrix(w0)
        blocks = np.zeros((n + 3, nb))
        blocks[:, :2] = _horizontal_spline(layout, stage, h)
        if form.slack:
            blocks[1:n + 1, 2] = np.maximum(stage[layout.stage["zmp_slack"]][0], 0.0)
        y0 = blocks.ravel()

    lb = np.full((n, form.n_rows), -np.inf)
    ub = np.full((n, form.n_rows), np.inf)
    for index, col, m in form.columns:
        if index < 0:
            lb[:, col] = 0.0
            continue
        block = nlp.blocks[index]
        rows = block.rows()
        lb[block.nodes, col:col + m] = nlp.lbg[rows]
        ub[block.nodes, col:col + m] = nlp.ubg[rows]
    # Rows that read no variable (the padding edges 0 p <= 1 of the support polygons) drop
    # out when they hold; a violated one is left in for the solver to report. Such a row
    # keeps its value at two scattered points (a row that reads a variable changes there
    # unless the step happens to be orthogonal to its gradient); values cost a tenth of
    # derivatives.
    r_a = evaluator.values(structure.gather(y0))[1]
    r_b = evaluator.values(structure.gather(y0 + 1e-3 * (2.0 * _spread(len(y0)) - 1.0)))[1]
    constant = r_a == r_b
    holds = (r_a >= lb) & (r_a <= ub)
    lb[constant & holds] = -np.inf
    ub[constant & holds] = np.inf
    if np.any(np.isfinite(lb) & np.isfinite(ub)):  # pragma: no cover - no family has one
        raise SolveError("solver.name = 'banded' takes one-sided rows only")
    sign = np.where(np.isfinite(lb), 1.0, np.where(np.isfinite(ub), -1.0, 0.0))
    bound = np.where(np.isfinite(lb), lb, np.where(np.isfinite(ub), ub, 0.0))

    eq, rhs, boundary_rows = _boundary_rows(nlp, form, heights, q, zg, structure)
    fixed = []
    if form.slack:  # the slack slots of the three blocks no node owns
        fixed += [nb * j + 2 for j in (0, n + 1, n + 2)]
    if float(layout.global_param(p, "w_jerk")) == 0.0:  # P_{N+1} then enters nothing
        fixed += [nb * (n + 2), nb * (n + 2) + 1]
    stiff, weight = _jerk_rows(nb), np.full((n, 2), 2.0 * float(layout.global_param(
        p, "w_jerk")) / h**5)
    tracking = float(layout.global_param(p, "w_zmp")) * h
    augmented = float(weight.max() * np.sum(stiff[0] ** 2)) > AUGMENT_RATIO * tracking
    if not augmented:
        rows_u, cols_u = np.triu_indices(structure.width)
        evaluator.fold_stiff = weight @ (stiff[:, rows_u] * stiff[:, cols_u])
    problem = interior_point.WindowProblem(
        structure=structure, sign=sign, bound=bound, evaluator=evaluator, eq_matrix=eq,
        eq_rhs=rhs, fixed=np.array(fixed, dtype=np.int64),
        stiff=stiff if augmented else np.zeros((0, structure.width)),
        stiff_weight=weight if augmented else np.zeros((n, 0)))
    return _Instance(problem, evaluator, heights, y0, boundary_rows)


def _boundary_rows(nlp: Nlp, form: BandedForm, heights: Array, q: Array, zg: Array,
                   structure: interior_point.WindowStructure) -> tuple[Array, Array,
                                                                       NDArray[np.int_]]:
    """The boundary rows as ``A y = b``, and their rows in ``g``.

    They are linear in the control points.
    """
    n_vars = structure.n_vars
    if form.boundary is None:
        return np.zeros((0, n_vars)), np.zeros(0), np.zeros(0, dtype=np.int64)
    n, width = nlp.layout.n, structure.width
    y0, y1 = ca.SX.sym("a", width), ca.SX.sym("b", width)
    res = form.boundary(y0, q[0], heights[0], y1, q[-1], heights[-1], zg)
    fun = ca.Function("boundary_linear", [y0, y1], [res, ca.jacobian(res, ca.vertcat(y0, y1))])
    r0, jac = (np.asarray(v) for v in fun(np.zeros(width), np.zeros(width)))
    r0 = r0.ravel()
    eq = np.zeros((len(r0), n_vars))
    eq[:, :width] += jac[:, :width]
    start = (n - 1) * structure.nb
    eq[:, start:start + width] += jac[:, width:]
    reads = np.abs(eq).max(axis=1) > 0
    # A row on the heights alone holds by the height spline, to the rounding of an
    # acceleration from positions (about eps / h^2).
    h = float(nlp.layout.global_param(nlp.p_value, "h"))
    if np.any(~reads & (np.abs(r0) > 1e-9 + 1e-12 / h**2)):
        raise SolveError("solver.name = 'banded': a boundary row on the prescribed height "
                         "does not hold for the height spline")
    offset = next(b.row_offset for b in nlp.blocks if b.name == "boundary")
    assert offset is not None
    return eq[reads], -r0[reads], np.flatnonzero(reads) + offset


def _stage_matrix(nlp: Nlp, form: BandedForm, y: Array, heights: Array) -> Array:
    """The NLP's stage matrix (stage.size, N) of the spline ``y``."""
    layout, n = nlp.layout, nlp.layout.n
    p = nlp.p_value
    h = float(layout.global_param(p, "h"))
    gravity = float(layout.global_param(p, "gravity"))
    points = y.reshape(n + 3, form.nb)
    c, v, a, j = (arr.copy() for arr in bspline.node_states(points[:, :2], h))
    j[-1] = 0.0
    stage = np.zeros((layout.stage.size, n))
    stage[layout.stage["com"]] = np.column_stack([c, heights[:, 0]]).T
    stage[layout.stage["com_vel"]] = np.column_stack([v, heights[:, 1]]).T
    stage[layout.stage["com_acc"]] = np.column_stack([a, heights[:, 2]]).T
    stage[layout.stage["jerk"]] = np.column_stack([j, heights[:, 3]]).T
    ratio = heights[:, 0] / (gravity + heights[:, 2])
    stage[layout.stage["zmp"]] = (c - ratio[:, None] * a).T
    if form.slack:
        stage[layout.stage["zmp_slack"]] = points[1:n + 1, 2]
    return stage


def form_key(nlp: Nlp) -> tuple[object, ...]:
    """What the node functions depend on (the key of the cached form).

    The families and their rows, the optional variables and the switches, not the grid:
    NLPs on other grids share the functions.
    """
    layout = nlp.layout
    return ("banded", tuple((b.name, b.m) for b in nlp.blocks), nlp.rows.labels,
            layout.stage.size, layout.node_params.size, layout.global_params.size,
            structure_settings(nlp.problem), nlp.problem.solver.compile)


FORMS_KEPT = 16
"""Forms kept in the process (:func:`_form`), the least recently used dropped first."""

_forms: OrderedDict[tuple[object, ...], BandedForm] = OrderedDict()
_forms_lock = threading.RLock()
"""Guards ``_forms`` and every form's mapped functions (reentrant: creating a form may map)."""


def _form(nlp: Nlp) -> BandedForm:
    """The form of ``nlp``'s structure, created once per process.

    Created, or loaded from the disk where an earlier process stored it
    (:meth:`BandedForm.create`). Creating it (the symbolic node functions, their
    derivatives, the compiled library's lookup) takes about 15 ms, as long as a third of a
    solve at 10 ms, and a notebook or a sweep builds many NLPs of one structure, each with
    a fresh :class:`SolverCache` unless the caller keeps one. The forms hold nothing of any
    one NLP's numbers; threads share their functions, each evaluator with its own CasADi
    buffers. A form made interpreted (no compiler, or a failed build) stays so for the
    process. :func:`forget_forms` forgets them all (the set-up benchmarks do, to time
    set-up; a stored form is then loaded, not made).
    """
    key = form_key(nlp)
    with _forms_lock:  # held while creating: threads of one process build a form once
        form = _forms.get(key)
        if form is None:
            form = _forms[key] = BandedForm.create(nlp)
            while len(_forms) > FORMS_KEPT:
                _forms.popitem(last=False)
        _forms.move_to_end(key)
        return form


def forget_forms() -> None:
    """Drop the forms kept in this process (:func:`_form`): the next solve creates its own."""
    with _forms_lock:
        _forms.clear()


MIN_COARSENING = 8
"""The coarse start (``solver.coarse_dt``) needs a coarse grid at least this much coarser:
it costs a build and a solve of its own, which 5 times coarser no longer repaid in fine
iterations (benchmarks/README.md, "Measurements behind the solver constants")."""


WARM_START: dict[str, Any] = {"slack_floor": 3e-3, "mu_init": 1e-3}
"""The barrier path's start from the coarse solution or a given guess (a warm start; the
correction loop's re-solves start from the last slacks and multipliers instead, with this as
their fallback, :data:`DUAL_WARM_MAX_ITER`; :class:`interior_point.Options`): the
cold start's slack floor (:attr:`interior_point.Options.slack_floor`, 0.1) puts the nearly
active rows 0.1 (m, rad) inside their bounds and drove the first iterations away from the
coarse optimum; these values took fewest fine iterations over the bundled problems at 1 to
2.5 ms, with the same objectives (benchmarks/README.md)."""


DUAL_WARM_TOL = 0.1
"""A solve started from the last solve's slacks and multipliers (the correction loop's
re-solves, :class:`interior_point.WarmStart`) stops at this fraction of ``solver.tol``: it
comes to the optimum by another path than the primal start it replaces, and at
``solver.tol`` (absolute on objectives below 1) the two stopped measurably apart; at a tenth
it stops nearer the optimum than the primal start, for one iteration more or none
(benchmarks/README.md, "Re-solves from the last slacks and multipliers")."""

DUAL_WARM_FOLDED_ONLY = True
"""The start from the last slacks and multipliers is taken only where the Newton matrix is
factorised folded (:data:`AUGMENT_RATIO`): on the fine grids of the augmented form, whose NLP
has nearby local optima that the start decides, it reached other optima than the primal
start (benchmarks/README.md)."""

DUAL_WARM_MAX_ITER = 25
"""A start from the last slacks and multipliers that has not converged after this many
iterations is abandoned for the start from the primal point alone (:data:`WARM_START`): more
than the primal start takes on the bundled re-solves at 10 ms, so a slow warm start costs
at most this."""


def _coarse_start(nlp: Nlp, form: BandedForm,
                  cache: SolverCache) -> tuple[Array, int] | None:
    """Control points (n + 3, nb) from the problem solved on a coarser grid.

    With the coarse solve's iterations; None where no coarse grid applies or its solve fails.
    """
    problem, layout = nlp.problem, nlp.layout
    n = layout.n
    h = float(layout.global_param(nlp.p_value, "h"))
    # The coarse step: a whole number of fine intervals near coarse_dt that divides the walk
    # (h is the target dt stretched so that the grid spans the walk exactly, hence round).
    factor = next((r for r in range(round(problem.solver.coarse_dt / h), MIN_COARSENING - 1,
                                    -1) if (n - 1) % r == 0), None)
    if factor is None:
        return None
    coarse = dataclasses.replace(
        problem, discretisation=dataclasses.replace(problem.discretisation, dt=factor * h),
        solver=dataclasses.replace(problem.solver, coarse_dt=0.0))
    try:
        validate(coarse, "the coarse start")
    except ProblemError:  # e.g. the coarse grid leaves a contact phase one interval
        return None
    coarse_nlp = build_nlp(coarse)
    try:
        # (Not projected: the fine solve's iterations, and which of the nearby optima it
        # reaches, move with 1e-6 m changes of this solution: the path of the coarse start
        # is kept as it was, benchmarks/README.md.)
        result = solve(coarse_nlp, cache, project_start=False)
    except SolveError:
        return None
    if not result.success:
        return None
    coarse_layout = coarse_nlp.layout
    stage = coarse_layout.stage_matrix(result.w)
    start = np.zeros((n + 3, form.nb))
    start[:, :2] = bspline.refine(_horizontal_spline(coarse_layout, stage, factor * h),
                                  factor * h, factor)
    if form.slack:
        coarse_t = np.arange(coarse_layout.n) * factor * h
        start[1:n + 1, 2] = np.interp(np.arange(n) * h, coarse_t, np.maximum(
            stage[coarse_layout.stage["zmp_slack"]][0], 0.0))
    return start, result.iterations


def solve(nlp: Nlp, cache: SolverCache, w0: Array | None = None, *,
          project_start: bool = True,
          warm: interior_point.WarmStart | None = None) -> SolverResult:
    """Solve ``nlp`` in spline form; the result reads like the Ipopt path's.

    Without an initial guess (``w0``, or one given to :func:`optgait.nlp.build.build_nlp`),
    on a grid fine enough for ``solver.coarse_dt``, the solve starts from the problem's
    solution on the coarse grid (counted in ``solve_s`` and in ``solver.max_wall_time``),
    else from the closed-form guess, moved into its rows' reach unless ``project_start`` is
    False (:mod:`optgait.nlp.start_projection`).

    Raises :class:`~optgait.errors.SolveError` only for a problem the spline form cannot
    take (a refusal); any failure after that is a result with ``success`` False and a
    one-line ``return_status``, ``infeasible`` True where the interior point found the
    problem locally infeasible, and finite arrays (the least infeasible iterate).
    """
    reason = banded_unsupported(nlp.problem)
    if reason is not None:
        raise SolveError(f"solver.name = 'banded': {reason[0]} {reason[1]}")
    form, setup_s = cache.get_or_create(form_key(nlp), lambda: _form(nlp))
    start = time.perf_counter()
    try:
        return _solve_form(nlp, form, cache, w0, setup_s, start, project_start, warm)
    except SolveError:
        raise
    except Exception as exc:  # a failure of the backend is a status
        # (the interior point itself never raises; this is the set-up around it)
        message = " ".join(str(exc).split())[:200]
        w = np.nan_to_num(np.asarray(nlp.w0 if w0 is None else w0, float), nan=0.0,
                          posinf=0.0, neginf=0.0)
        return SolverResult(w=w, objective=0.0, lam_g=np.zeros(len(nlp.lbg)), success=False,
                            infeasible=False,
                            return_status=f"Error_In_Step_Computation: {type(exc).__name__}: "
                                          f"{message}", iterations=0, setup_s=setup_s,
                            solve_s=time.perf_counter() - start, solver="banded")


def _solve_form(nlp: Nlp, form: BandedForm, cache: SolverCache, w0: Array | None,
                setup_s: float, start: float, project_start: bool = True,
                warm: interior_point.WarmStart | None = None) -> SolverResult:
    """:func:`solve` once the form is made."""
    coarse = (_coarse_start(nlp, form, cache) if w0 is None and not nlp.warm_started
              else None)
    inst = _instance(nlp, form, nlp.w0 if w0 is None else w0,
                     None if coarse is None else coarse[0])
    warm_primal = coarse is not None or w0 is not None or nlp.warm_started
    y0 = inst.y0
    if not warm_primal and project_start:  # the closed-form guess, moved into its rows' reach
        try:
            y0 = start_projection.project(inst.problem, y0, float(
                nlp.layout.global_param(nlp.p_value, "h")))
        except Exception:  # only a better start: any failure of it keeps the guess
            y0 = inst.y0
    options = nlp.problem.solver
    ip_options = interior_point.Options(  # the wall time left after the start's making
        tol=options.tol, constr_viol_tol=max(options.tol, 1e-9), max_iter=options.max_iter,
        max_wall_time=max(options.max_wall_time - (time.perf_counter() - start), 0.0),
        print_level=options.print_level, compiled=options.compile)
    if warm_primal:
        ip_options = dataclasses.replace(ip_options, **WARM_START)
    result = None
    dual_iterations = 0
    dual = None if warm is None else "not of these rows"
    if warm is not None and DUAL_WARM_FOLDED_ONLY and len(inst.problem.stiff):
        dual = "not on the augmented form (a fine grid)"
    elif warm is not None and w0 is not None and interior_point.warm_fits(inst.problem, warm):
        # From the last solve's slacks and multipliers; where that fails, or takes more
        # than DUAL_WARM_MAX_ITER iterations, from its primal point alone (below).
        first = interior_point.solve(inst.problem, y0, dataclasses.replace(
            ip_options, max_iter=min(ip_options.max_iter, DUAL_WARM_MAX_ITER),
            tol=DUAL_WARM_TOL * ip_options.tol), warm)
        if first.status == interior_point.SUCCEEDED and first.warm_started:
            result, dual = first, "kept"
        else:
            dual_iterations = first.iterations
            dual = f"dropped after {first.iterations} iterations ({first.status})"
            ip_options = dataclasses.replace(ip_options, max_wall_time=max(
                options.max_wall_time - (time.perf_counter() - start), 0.0))
    if result is None:
        result = interior_point.solve(inst.problem, y0, ip_options)
    stage = _stage_matrix(nlp, form, result.y, inst.heights)
    w = nlp.layout.pack(stage)
    lam_g = np.zeros(len(nlp.lbg))
    for index, col, m in form.columns:
        if index >= 0:
            block = nlp.blocks[index]
            # CasADi's sign convention: positive on an upper bound, negative on a lower one.
            lam_g[block.rows()] = -(inst.problem.sign * result.lam)[block.nodes,
                                                                       col:col + m]
    lam_g[inst.boundary_rows] = result.nu
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(lam_g))
            and np.isfinite(result.objective)):  # pragma: no cover - the solver checks
        raise FloatingPointError("a non-finite solution")
    solve_s = time.perf_counter() - start
    success = result.status == interior_point.SUCCEEDED
    return SolverResult(w=w, objective=result.objective, lam_g=lam_g, success=success,
                        infeasible=result.infeasible, return_status=result.status,
                        iterations=result.iterations + dual_iterations, setup_s=setup_s,
                        solve_s=solve_s, solver="banded",
                        coarse_iterations=0 if coarse is None else coarse[1],
                        warm=result.warm, dual_warm_start=dual)

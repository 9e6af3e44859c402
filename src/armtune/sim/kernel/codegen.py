"""Generate straight-line dynamics code specialised to one kinematic chain.

The recursive algorithms of :mod:`armtune.sim.dynamics` spend most of their time multiplying by the
zeros and ones of the joint placements (a D-H twist of -90 degrees is a permutation) and walking
loops. Here the same algorithms (CRBA for M(q), RNEA for C qd + G - J^T W, Cholesky for the solve)
are run once on symbolic scalars: a tiny tracer folds the constant structure (placements, axes,
gravity, flange offset) into the arithmetic and records every remaining multiply-add as one line of
Python. The inertial parameters, armature, joint state and wrench stay inputs, so the same code serves
a nominal model and any plant with the same kinematics (mass mismatch, payload, friction). Numba
compiles the result. A symbolic engine (SymPy) would expand expressions and need a separate CSE pass;
the tracer emits the recursion's own common subexpressions directly, in well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armtune.robot.model import RobotModel

_SNAP = 1e-14


@dataclass(frozen=True)
class Term:
    """A symbolic scalar: ``coef * name``."""

    coef: float
    name: str


Value = float | Term


def _snap(x: float) -> float:
    if abs(x) < _SNAP:
        return 0.0
    if abs(abs(x) - 1.0) < _SNAP:
        return float(np.sign(x))
    return float(x)


def _lit(x: float) -> str:
    return repr(float(x))


class Tracer:
    """Records the arithmetic on :class:`Term` values as lines of Python, folding constants."""

    def __init__(self, indent: str = "    ") -> None:
        self.lines: list[str] = []
        self.count = 0
        self.indent = indent

    def emit(self, line: str) -> None:
        self.lines.append(self.indent + line)

    def new(self, expr: str, prefix: str = "t") -> Term:
        name = f"{prefix}{self.count}"
        self.count += 1
        self.emit(f"{name} = {expr}")
        return Term(1.0, name)

    def input(self, name: str, expr: str) -> Term:
        self.emit(f"{name} = {expr}")
        return Term(1.0, name)

    def dot(self, pairs: list[tuple[Value, Value]], const: float = 0.0) -> Value:
        """``const + sum(a * b)`` with zeros dropped, constants folded and unit factors removed."""
        terms: dict[str, float] = {}
        order: list[str] = []
        for a, b in pairs:
            if isinstance(a, float) and isinstance(b, float):
                const += a * b
                continue
            if isinstance(a, float) or isinstance(b, float):
                c, t = (a, b) if isinstance(a, float) else (b, a)
                if c == 0.0 or t.coef == 0.0:
                    continue
                key, coef = t.name, c * t.coef
            else:
                if a.coef == 0.0 or b.coef == 0.0:
                    continue
                x, y = sorted((a.name, b.name))
                key, coef = f"{x} * {y}", a.coef * b.coef
            if key not in terms:
                order.append(key)
                terms[key] = 0.0
            terms[key] += coef
        parts = [(terms[k], k) for k in order if terms[k] != 0.0]
        if not parts:
            return float(const)
        if len(parts) == 1 and const == 0.0 and " * " not in parts[0][1]:
            return Term(parts[0][0], parts[0][1])
        expr = ""
        for coef, key in parts:
            if coef == 1.0:
                piece = key
            elif coef == -1.0:
                piece = f"-{key}"
            else:
                piece = f"{_lit(coef)} * {key}"
            expr = (
                piece
                if not expr
                else (f"{expr} - {piece[1:]}" if piece.startswith("-") else f"{expr} + {piece}")
            )
        if const != 0.0:
            expr = f"{expr} + {_lit(const)}"
        return self.new(expr)

    def add(self, *values: Value) -> Value:
        return self.dot([(1.0, v) for v in values])

    def mul(self, a: Value, b: Value) -> Value:
        return self.dot([(a, b)])

    def value(self, v: Value) -> str:
        """Python source of a value (to store it in an output)."""
        if isinstance(v, float):
            return _lit(v)
        if v.coef == 1.0:
            return v.name
        return f"{_lit(v.coef)} * {v.name}"


# --- symbolic 3-vector algebra ------------------------------------------------------------------
def _cross(tr: Tracer, a: list[Value], b: list[Value]) -> list[Value]:
    return [
        tr.dot([(a[1], b[2])] + _neg_pair(a[2], b[1])),
        tr.dot([(a[2], b[0])] + _neg_pair(a[0], b[2])),
        tr.dot([(a[0], b[1])] + _neg_pair(a[1], b[0])),
    ]


def _neg_pair(a: Value, b: Value) -> list[tuple[Value, Value]]:
    if isinstance(a, float):
        return [(-a, b)]
    return [(Term(-a.coef, a.name), b)]


def _matvec(tr: Tracer, R: list[list[Value]], v: list[Value]) -> list[Value]:
    return [tr.dot([(R[r][k], v[k]) for k in range(3)]) for r in range(3)]


def _matTvec(tr: Tracer, R: list[list[Value]], v: list[Value]) -> list[Value]:
    return [tr.dot([(R[k][c], v[k]) for k in range(3)]) for c in range(3)]


def _matmul(tr: Tracer, A: list[list[Value]], B: list[list[Value]]) -> list[list[Value]]:
    return [[tr.dot([(A[r][k], B[k][c]) for k in range(3)]) for c in range(3)] for r in range(3)]


class _Chain:
    """The snapped constant structure of a robot and its symbolic joint rotations."""

    def __init__(self, robot: RobotModel) -> None:
        self.n = robot.n
        self.R0, self.p0, self.axes = [], [], []
        for i in range(robot.n):
            T = robot.base @ robot.placements[i] if i == 0 else robot.placements[i]
            self.R0.append([[_snap(T[r, c]) for c in range(3)] for r in range(3)])
            self.p0.append([_snap(T[r, 3]) for r in range(3)])
            self.axes.append([_snap(a) for a in robot.axes[i]])
        self.flange_p = [_snap(x) for x in robot.flange[:3, 3]]
        self.gravity = [_snap(x) for x in robot.gravity]

    def rotations(self, tr: Tracer) -> list[list[list[Value]]]:
        Rs = []
        for i in range(self.n):
            c = tr.input(f"c{i}", f"np.cos(q[{i}])")
            s = tr.input(f"s{i}", f"np.sin(q[{i}])")
            ax, ay, az = self.axes[i]
            if (ax, ay, az) == (0.0, 0.0, 1.0):
                Ra: list[list[Value]] = [[c, Term(-1.0, s.name), 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            else:
                v = tr.dot([(-1.0, c)], 1.0)
                axis = (ax, ay, az)
                Ra = [[0.0] * 3 for _ in range(3)]
                skew = [[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]]
                for r in range(3):
                    for k in range(3):
                        pairs = [(axis[r] * axis[k], v), (skew[r][k], s)]
                        if r == k:
                            pairs.append((1.0, c))
                        Ra[r][k] = tr.dot(pairs)
            Rs.append(_matmul(tr, self.R0[i], Ra))  # type: ignore[arg-type]
        return Rs


def _inertials(tr: Tracer, n: int) -> list[list[Value]]:
    return [[tr.input(f"P{i}_{j}", f"P[{i}, {j}]") for j in range(10)] for i in range(n)]


def _inertia_times(tr: Tracer, Pi: list[Value], w: list[Value]) -> list[Value]:
    I = [[Pi[4], Pi[5], Pi[6]], [Pi[5], Pi[7], Pi[8]], [Pi[6], Pi[8], Pi[9]]]
    return _matvec(tr, I, w)


def _emit_mass_matrix(chain: _Chain) -> str:
    tr = Tracer()
    n = chain.n
    Rs = chain.rotations(tr)
    C = _inertials(tr, n)
    out: dict[tuple[int, int], Value] = {}
    for i in range(n - 1, -1, -1):
        ax = chain.axes[i]
        nf = _inertia_times(tr, C[i], ax)  # type: ignore[arg-type]
        ff = _cross(tr, ax, C[i][1:4])  # type: ignore[arg-type]
        out[(i, i)] = tr.dot([(ax[k], nf[k]) for k in range(3)])
        for j in range(i, 0, -1):
            t = _matvec(tr, Rs[j], ff)
            u = _matvec(tr, Rs[j], nf)
            pxt = _cross(tr, chain.p0[j], t)  # type: ignore[arg-type]
            nf = [tr.add(u[k], pxt[k]) for k in range(3)]
            ff = t
            aj = chain.axes[j - 1]
            out[(i, j - 1)] = tr.dot([(aj[k], nf[k]) for k in range(3)])
        if i > 0:
            C[i - 1] = _child_inertia(tr, C[i - 1], C[i], Rs[i], chain.p0[i])
    for (i, j), v in out.items():
        src = tr.value(v)
        if i == j:
            tr.emit(f"M[{i}, {i}] = {src} + arm[{i}]")
        else:
            tr.emit(f"M[{i}, {j}] = {src}")
            tr.emit(f"M[{j}, {i}] = M[{i}, {j}]")
    body = "\n".join(tr.lines)
    return f"@njit(cache=True, _nrt=False)\ndef mass_matrix(q, S, P, arm, M):\n{body}\n"


def _child_inertia(
    tr: Tracer, parent: list[Value], child: list[Value], R: list[list[Value]], p: list[float]
) -> list[Value]:
    m = child[0]
    hr = _matvec(tr, R, child[1:4])
    Io = [[child[4], child[5], child[6]], [child[5], child[7], child[8]], [child[6], child[8], child[9]]]
    RI = _matmul(tr, R, Io)
    ph = tr.dot([(p[k], hr[k]) for k in range(3)])
    pp = float(sum(x * x for x in p))
    new = list(parent)
    new[0] = tr.add(parent[0], m)
    for k in range(3):
        new[1 + k] = tr.dot([(1.0, parent[1 + k]), (1.0, hr[k]), (p[k], m)])
    for idx, (r, c) in zip(range(4, 10), ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True):
        pairs: list[tuple[Value, Value]] = [(1.0, parent[idx])]
        pairs += [(RI[r][k], R[c][k]) for k in range(3)]
        pairs += [(-p[c], hr[r]), (-p[r], hr[c]), (-p[r] * p[c], m)]
        if r == c:
            pairs += [(2.0, ph), (pp, m)]
        new[idx] = tr.dot(pairs)
    return new


def _emit_bias(chain: _Chain, with_wrench: bool) -> str:
    tr = Tracer()
    n = chain.n
    Rs = chain.rotations(tr)
    P = _inertials(tr, n)
    qd = [tr.input(f"qd{i}", f"qd[{i}]") for i in range(n)]
    w: list[Value] = [0.0, 0.0, 0.0]
    dw: list[Value] = [0.0, 0.0, 0.0]
    a: list[Value] = [-g for g in chain.gravity]
    ws, dws, acc = [], [], []
    for i in range(n):
        R, p, ax = Rs[i], chain.p0[i], chain.axes[i]
        t1 = _cross(tr, w, p)  # type: ignore[arg-type]
        t2 = _cross(tr, w, t1)
        t3 = _cross(tr, dw, p)  # type: ignore[arg-type]
        ao = [tr.add(a[k], t3[k], t2[k]) for k in range(3)]
        wl = _matTvec(tr, R, w)
        dwl = _matTvec(tr, R, dw)
        al = _matTvec(tr, R, ao)
        wxa = _cross(tr, wl, ax)  # type: ignore[arg-type]
        w = [tr.dot([(1.0, wl[k]), (ax[k], qd[i])]) for k in range(3)]
        dw = [tr.dot([(1.0, dwl[k]), (wxa[k], qd[i])]) for k in range(3)]
        a = al
        ws.append(w)
        dws.append(dw)
        acc.append(a)
    f, m = [], []
    for i in range(n):
        wi, dwi, ai, Pi = ws[i], dws[i], acc[i], P[i]
        h = Pi[1:4]
        t1 = _cross(tr, wi, h)
        t2 = _cross(tr, wi, t1)
        t3 = _cross(tr, dwi, h)
        f.append([tr.dot([(Pi[0], ai[k]), (1.0, t3[k]), (1.0, t2[k])]) for k in range(3)])
        Iw = _inertia_times(tr, Pi, wi)
        wIw = _cross(tr, wi, Iw)
        Idw = _inertia_times(tr, Pi, dwi)
        hxa = _cross(tr, h, ai)
        m.append([tr.add(Idw[k], wIw[k], hxa[k]) for k in range(3)])
    if with_wrench:
        Wv = [tr.input(f"W{k}", f"W[{k}]") for k in range(6)]
        Rw = Rs[0]
        for i in range(1, n):
            Rw = _matmul(tr, Rw, Rs[i])
        fl = _matTvec(tr, Rw, Wv[:3])
        ml = _matTvec(tr, Rw, Wv[3:])
        rxf = _cross(tr, chain.flange_p, fl)  # type: ignore[arg-type]
        f[n - 1] = [tr.dot([(1.0, f[n - 1][k]), (-1.0, fl[k])]) for k in range(3)]
        m[n - 1] = [tr.dot([(1.0, m[n - 1][k]), (-1.0, ml[k]), (-1.0, rxf[k])]) for k in range(3)]
    for i in range(n - 1, -1, -1):
        ax = chain.axes[i]
        tr.emit(f"out[{i}] = {tr.value(tr.dot([(ax[k], m[i][k]) for k in range(3)]))}")
        if i > 0:
            R, p = Rs[i], chain.p0[i]
            t1 = _matvec(tr, R, f[i])
            t2 = _matvec(tr, R, m[i])
            t3 = _cross(tr, p, t1)  # type: ignore[arg-type]
            f[i - 1] = [tr.add(f[i - 1][k], t1[k]) for k in range(3)]
            m[i - 1] = [tr.add(m[i - 1][k], t2[k], t3[k]) for k in range(3)]
    body = "\n".join(tr.lines)
    name = "_bias_wrench" if with_wrench else "_bias_free"
    args = "q, qd, P, W, out" if with_wrench else "q, qd, P, out"
    return f"@njit(cache=True, _nrt=False)\ndef {name}({args}):\n{body}\n"


def _emit_cholesky(n: int) -> str:
    lines = ["@njit(cache=True, _nrt=False)", "def cholesky_solve(M, b, x):"]
    for j in range(n):
        terms = " - ".join([f"M[{j}, {j}]"] + [f"L{j}_{k} * L{j}_{k}" for k in range(j)])
        lines.append(f"    d{j} = {terms}")
        lines.append(f"    if not d{j} > 0.0:")
        lines.append("        return False")
        lines.append(f"    L{j}_{j} = np.sqrt(d{j})")
        lines.append(f"    r{j} = 1.0 / L{j}_{j}")
        for i in range(j + 1, n):
            terms = " - ".join([f"M[{i}, {j}]"] + [f"L{i}_{k} * L{j}_{k}" for k in range(j)])
            lines.append(f"    L{i}_{j} = ({terms}) * r{j}")
    for i in range(n):
        terms = " - ".join([f"b[{i}]"] + [f"L{i}_{k} * y{k}" for k in range(i)])
        lines.append(f"    y{i} = ({terms}) * r{i}")
    for i in range(n - 1, -1, -1):
        terms = " - ".join([f"y{i}"] + [f"L{k}_{i} * z{k}" for k in range(i + 1, n)])
        lines.append(f"    z{i} = ({terms}) * r{i}")
    for i in range(n):
        lines.append(f"    x[{i}] = z{i}")
    lines.append("    return True")
    return "\n".join(lines) + "\n"


_BIAS_DISPATCH = """@njit(cache=True, inline="always")
def bias(q, qd, S, P, arm, W, out):
    if WRENCH and (W[0] != 0.0 or W[1] != 0.0 or W[2] != 0.0 or W[3] != 0.0 or W[4] != 0.0 or W[5] != 0.0):
        _bias_wrench(q, qd, P, W, out)
    else:
        _bias_free(q, qd, P, out)
"""


def generate_dynamics(robot: RobotModel) -> str:
    """Python source of ``mass_matrix``, ``bias`` and ``cholesky_solve`` specialised to ``robot``.

    The functions have the signatures of their generic twins in :mod:`armtune.sim.dynamics`
    (the structure array ``S`` is accepted and ignored: it is folded into the code). ``bias``
    reads the kernel module's feature flag ``WRENCH``: where it is False the wrench term is never
    compiled (:mod:`armtune.sim.kernel.template`). ``N_JOINTS``, the chain's joint count, is the kernel's
    compile-time loop bound (:func:`armtune.sim.kernel.template._joints`).
    """
    chain = _Chain(robot)
    parts = [
        f"N_JOINTS = {robot.n}",
        _emit_mass_matrix(chain),
        _emit_bias(chain, with_wrench=False),
        _emit_bias(chain, with_wrench=True),
        _BIAS_DISPATCH,
        _emit_cholesky(robot.n),
    ]
    return "\n\n".join(parts)

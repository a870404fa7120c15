#!/usr/bin/env python3
"""Generate kernels/diffusion_mg_rap.cl: the black-box interpolation weights and the Galerkin
coarse-operator kernels of the multigrid plan, as straight-line code (docs/diffusion-solver.md).

Interpolation (Dendy 1982): column I of P is stored as W_I[a] = P(f(I)+a, I), a in {-1,0,1}^3,
f(I) the fine node of coarse node I. A fine node f(I)+a with a nonzero on the axes O is
interpolated along O (it is odd there, unless its weight is 0): its value is the average of its
neighbours f(I)+a+s, s nonzero only on O, weighted by the stencil collapsed over the other axes,
c(s) = -sum_{t : t_O = s_O} a(i, i+t), so
  W_I[a] = sum_s c(s) W_I[a+s] / sum_s c(s)   (W_I[a+s] = 0 outside {-1,0,1}^3, W_I[0] = 1).
Edge points so follow the 1D couplings summed over the cross-section, face points the 9-point
stencil summed along the normal, cell points the whole stencil. The denominators leave out the
diagonal excess, so every row of P sums to 1 up to the storage: the weights are 8-bit fixed
point (k 2^-7), which leaves P 1 = 1 + d with |d| up to 8 half units (1/32); the Galerkin row
sums take that into account (below). A collapsed coupling below COH_MG_MIN_COUPLING (a tiny positive number) is raised
to it: Galerkin coarse stencils can have positive off-diagonal entries, and after semi-coarsening
a collapsed sum can cancel to about zero or turn negative (weights of +-720 were seen on a
20x14x3 level); clamped, every weight is a convex combination in [0, 1], and a node whose
couplings all vanish is averaged uniformly. Which a are interpolated depends on the node (boundaries, the odd last node,
uncoarsened axes): a per-axis validity flag selects 0 for the others.

Galerkin: A_c(I, I+D) = sum_i sum_s P(i, I) a(i, i+s) P(i+s, I+D), summed in float and stored
as bfloat16 (coh_mg_bf16_of); the row sum (plane 13, a float plane) is
sum_a W_I[a] U(f(I)+a) with U = A (P 1) from the caller: the exact row sum of P^T A P, kept
apart because the diagonal nearly cancels the off-diagonal entries. Per axis only a few
(offset a of the fine node from f(I), step s) pairs can contribute: for D_d = 0 the 7 pairs with
a, a+s in {-1,0,1}; for D_d = +1 the 3 with a in {0,1}, a+s in {1,2} (mirrored for -1). The
partner weight is W_{I+D}[b], b = a + s - (f(I+D) - f(I)) per axis, looked up with a bounds check
(coh_mg_wget; an out-of-range b marks a neighbour outside the coarse grid). Arrays are padded
(COH_MG_PAD) so that every load is in bounds; the loads a zero weight multiplies are finite.
Usage: gen_mg_rap.py OUTPUT (then clang-format -i OUTPUT)."""
import sys

PAIRS = {0: [(-1, 0), (-1, 1), (0, -1), (0, 0), (0, 1), (1, -1), (1, 0)],
         1: [(0, 1), (1, 0), (1, 1)],
         -1: [(0, -1), (-1, 0), (-1, -1)]}
UPPER = [((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1) for t in range(14, 27)]
ALL26 = [((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1) for t in range(27) if t != 13]


def tindex(d):
    return (d[0] + 1) + 3 * (d[1] + 1) + 9 * (d[2] + 1)


def name(o):
    return "".join("m%d" % -v if v < 0 else "p%d" % v for v in o)


def offset_expr(o):
    parts = []
    if o[0]:
        parts.append("%d" % o[0])
    if o[1]:
        parts.append("%d * sy" % o[1])
    if o[2]:
        parts.append("%d * sz" % o[2])
    return " + ".join(parts) if parts else "0"


BF16_PLANES = {"a%d" % m for m in range(13)}


class Loads:
    """Deduplicated loads: each (array, node offset) becomes one private variable."""

    def __init__(self):
        self.names = {}
        self.lines = []

    def get(self, array, o):
        key = (array, o)
        if key not in self.names:
            var = "%s_%s" % (array.replace("[", "").replace("]", ""), name(o))
            self.names[key] = var
            if array in BF16_PLANES:  # a coarse off-diagonal plane: bfloat16
                self.lines.append("const float %s = coh_mg_bload(%s, base + %s);" %
                                  (var, array, offset_expr(o)))
            else:
                self.lines.append("const float %s = %s[base + %s];" % (var, array, offset_expr(o)))
        return self.names[key]


def add(o, s):
    return (o[0] + s[0], o[1] + s[1], o[2] + s[2])


def entry7(loads, i, s):
    """a(i, i+s) of the finest level from its link planes (lx, ly, lz: +axis links; ex: the
    diagonal excess), s on one axis at most."""
    planes = ["lx", "ly", "lz"]
    if s == (0, 0, 0):
        terms = []
        for d in range(3):
            back = list(i)
            back[d] -= 1
            terms.append(loads.get(planes[d], tuple(back)))
            terms.append(loads.get(planes[d], i))
        terms.append(loads.get("ex", i))
        return "(" + " + ".join(terms) + ")"
    d = [k for k in range(3) if s[k]][0]
    if s[d] > 0:
        return "-" + loads.get(planes[d], i)
    back = list(i)
    back[d] -= 1
    return "-" + loads.get(planes[d], tuple(back))


def off27(loads, i, s):
    t = tindex(s)
    if t > 13:
        return loads.get("a%d" % (t - 14), i)
    return loads.get("a%d" % (12 - t), add(i, s))


def entry27(loads, i, s, diag_cache):
    if s != (0, 0, 0):
        return off27(loads, i, s)
    if i not in diag_cache:
        var = "d_" + name(i)
        terms = " + ".join(off27(loads, i, q) for q in ALL26)
        diag_cache[i] = (var, "const float %s = %s - (%s);" % (var, loads.get("a13", i), terms))
    return diag_cache[i][0]


def wname(a):
    return "u_" + name(a)


AXES = (("x", "fx", "I", "nx", "mx", "cx"), ("y", "fy", "J", "ny", "my", "cy"),
        ("z", "fz", "K", "nz", "mz", "cz"))


BOX = "int x0, int y0, int z0, int x1, int y1, int z1"


def prologue(out):
    out.append("/* The box [x0, x1) x [y0, y1) x [z0, z1) of coarse nodes; a box 1 or 2 nodes wide in x "
               "runs with y as the first range dimension (PoCL vectorises work groups along it). */")
    out.append("const int thin = x1 - x0 <= 2, g0 = (int)get_global_id(0), g1 = (int)get_global_id(1);")
    out.append("const int I = (thin ? g1 : g0) + x0, J = (thin ? g0 : g1) + y0, "
               "K = (int)get_global_id(2) + z0;")
    out.append("if (I >= x1 || J >= y1 || K >= z1) return;")
    out.append("const int sy = nx, sz = nx * ny;")
    out.append("const int nf = nx * ny * nz, padf = COH_MG_PAD(nx, ny), planef = nf + 2 * padf;")
    out.append("const int nc = mx * my * mz, padc = COH_MG_PAD(mx, my), planec = nc + 2 * padc;")
    out.append("const int fx = coh_mg_fine_of(I, nx, cx), fy = coh_mg_fine_of(J, ny, cy), "
               "fz = coh_mg_fine_of(K, nz, cz);")
    out.append("const int base = padf + fx + sy * fy + sz * fz;")
    out.append("const int q = padc + I + mx * (J + my * K);")


def stencil_pointers(out, kind, src, excess=True):
    if kind == 7:
        out.append("__global const float *lx = %s, *ly = %s + planef, *lz = %s + 2 * planef%s;" %
                   (src, src, src, (", *ex = %s + 3 * planef" % src) if excess else ""))
    else:
        for m in range(13):
            out.append("__global const ushort *a%d = %s + %d * planef;" % (m, src, m))
        out.append("__global const float *a13 = (__global const float *)%s + "
                   "COH_MG_ROWSUM_AT(planef);" % src)


def coupling(loads, kind, i, t):
    """c(t) = -a(i, i+t) for t != 0, or None where the stencil has no such entry."""
    if kind == 7:
        if sum(1 for v in t if v) != 1:
            return None
        return entry7(loads, i, t)[1:]  # entry7 gives "-link"
    return "-" + off27(loads, i, t)


def interp_body(loads, kind, vector):
    """The weight of every interpolated offset a from the collapsed couplings (the definition in
    the docstring); `vector`: LANES-lane vectors with int masks as the validity flags."""
    body = []
    ty = VF if vector else "float"
    order = sorted(ALL26, key=lambda a: sum(1 for v in a if v))
    for a in order:
        O = [d for d in range(3) if a[d]]
        num, den = [], []
        for s in ALL26:
            if any(s[d] for d in range(3) if d not in O):
                continue
            ranges = [[s[d]] if d in O else [-1, 0, 1] for d in range(3)]
            terms = []
            for tz in ranges[2]:
                for ty_ in ranges[1]:
                    for tx in ranges[0]:
                        c = coupling(loads, kind, a, (tx, ty_, tz))
                        if c is not None:
                            terms.append(c)
            if not terms:
                continue
            cvar = "c_%s_%s" % (name(a), name(s))
            body.append("const %s %s = fmax(%s, COH_MG_MIN_COUPLING);" % (ty, cvar,
                                                                         " + ".join(terms)))
            den.append(cvar)
            b = add(a, s)
            if all(abs(v) <= 1 for v in b):
                num.append(cvar if b == (0, 0, 0) else "%s * w_%s" % (cvar, name(b)))
        flags = ["ok%s_%s" % ("xyz"[d], name((a[d],))) for d in O]
        num_s, den_s = " + ".join(num) if num else "0.0f", " + ".join(den)
        if vector:
            body.append("const %s w_%s = select((%s)(0.0f), (%s) / (%s), %s);" % (
                ty, name(a), ty, num_s, den_s, " & ".join(flags)))
        else:
            body.append("const float w_%s = %s ? (%s) / (%s) : 0.0f;" % (
                name(a), " && ".join(flags), num_s, den_s))
    return body


def interp_kernel(kind):
    loads = Loads()
    body = interp_body(loads, kind, False)
    out = []
    if kind == 7:
        out.append("/* Interpolation weights from the finest level's link planes. */")
        out.append("__kernel void coh_mg_interp7(__global const float *L, __global uchar *W, "
                   "int nx, int ny, int nz, int mx, int my, int mz, int cx, int cy, int cz, " + BOX + ") {")
    else:
        out.append("/* Interpolation weights from a 27-point level's 14 planes. */")
        out.append("__kernel void coh_mg_interp27(__global const ushort *Af, __global uchar *W, "
                   "int nx, int ny, int nz, int mx, int my, int mz, int cx, int cy, int cz, " + BOX + ") {")
    prologue(out)
    stencil_pointers(out, kind, "L" if kind == 7 else "Af", excess=False)
    out.append("/* Fine node f + a along an axis is interpolated (a = -1, +1): the axis is "
               "coarsened and the node odd and not the last. */")
    for axis, f, I, n, m_, c in AXES:
        for a in (-1, 1):
            out.append("const int ok%s_%s = %s && %s + %d >= 0 && %s + %d < %s - 1 && "
                       "((%s + %d) & 1);" % (axis, name((a,)), c, f, a, f, a, n, f, a))
    out.extend(loads.lines)
    out.extend(body)
    for t in range(27):
        a = ((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1)
        out.append("W[%d * planec + q] = %s;" % (
            t, "COH_MG_WONE" if t == 13 else
            "convert_uchar_sat_rte(w_%s * (float)COH_MG_WONE)" % name(a)))
    out.append("}")
    return "\n".join(out)


def kernel(kind):
    loads = Loads()
    diag_cache = {}
    sums = []
    partners = {}  # (D, m) -> variable of W_{I+D}[b(D, m)]
    per_axis_b = set()  # (axis, D_d, m_d)
    for D in UPPER:
        terms = []
        for (ax, sx) in PAIRS[D[0]]:
            for (ay, sy) in PAIRS[D[1]]:
                for (az, sz) in PAIRS[D[2]]:
                    s = (sx, sy, sz)
                    if kind == 7 and sum(1 for v in s if v) > 1:
                        continue
                    i = (ax, ay, az)
                    m = add(i, s)
                    key = (D, m)
                    if key not in partners:
                        partners[key] = "v_%s_%s" % (name(D), name(m))
                        for axis, Dd, md in zip("xyz", D, m):
                            per_axis_b.add((axis, Dd, md))
                    e = entry7(loads, i, s) if kind == 7 else entry27(loads, i, s, diag_cache)
                    terms.append("%s * %s * %s" % (wname(i), e, partners[key]))
        sums.append((tindex(D) - 14, terms))
    rowsum_terms = []
    for c in (-1, 0, 1):
        for b in (-1, 0, 1):
            for a in (-1, 0, 1):
                o = (a, b, c)
                rowsum_terms.append("%s * %s" % (wname(o), loads.get("U", o)))

    out = []
    if kind == 7:
        out.append("/* Galerkin product from the finest level: four padded planes (links to +x, "
                   "+y, +z, and the diagonal excess); U = A P 1 on the fine level. */")
        out.append("__kernel void coh_mg_rap7(__global const float *L, __global const uchar *W, "
                   "__global const float *U, __global ushort *Ac, int nx, int ny, int nz, int mx, "
                   "int my, int mz, int cx, int cy, int cz, " + BOX + ") {")
    else:
        out.append("/* Galerkin product from a 27-point level: 14 padded planes; U = A P 1 on the "
                   "fine level. */")
        out.append("__kernel void coh_mg_rap27(__global const ushort *Af, __global const uchar *W, "
                   "__global const float *U, __global ushort *Ac, int nx, int ny, int nz, int mx, "
                   "int my, int mz, int cx, int cy, int cz, " + BOX + ") {")
    prologue(out)
    stencil_pointers(out, kind, "L" if kind == 7 else "Af")
    for t in range(27):  # column I of P
        a = ((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1)
        out.append("const float %s = coh_mg_wload(W, %d * planec + q);" % (wname(a), t))
    out.append("/* f(I+D) - f(I) per axis; +-99 (an out-of-range partner offset) outside the "
               "coarse grid. */")
    for axis, f, I, n, m_, c in AXES:
        out.append("const int sh%s_p1 = %s + 1 < %s ? coh_mg_fine_of(%s + 1, %s, %s) - %s : 99;" %
                   (axis, I, m_, I, n, c, f))
        out.append("const int sh%s_m1 = %s > 0 ? coh_mg_fine_of(%s - 1, %s, %s) - %s : -99;" %
                   (axis, I, I, n, c, f))
    for axis, f, I, n, m_, c in AXES:
        for (ax_, Dd, md) in sorted(per_axis_b):
            if ax_ != axis:
                continue
            var = "b%s_%s_%s" % (axis, name((Dd,)), name((md,)))
            if Dd == 0:
                out.append("const int %s = %d;" % (var, md))
            else:
                out.append("const int %s = %d - sh%s_%s;" % (var, md, axis, name((Dd,))))
    for (D, m), var in partners.items():
        qoff = []
        if D[0]:
            qoff.append("%d" % D[0])
        if D[1]:
            qoff.append("%d * mx" % D[1])
        if D[2]:
            qoff.append("%d * mx * my" % D[2])
        out.append("const float %s = coh_mg_wget(W, planec, q%s, %s);" % (
            var, "".join(" + " + o for o in qoff),
            ", ".join("b%s_%s_%s" % (axis, name((Dd,)), name((md,)))
                      for axis, Dd, md in zip("xyz", D, m))))
    out.extend(loads.lines)
    for var, line in diag_cache.values():
        out.append(line)
    for m, terms in sums:
        out.append("Ac[%d * planec + q] = coh_mg_bf16_of(%s);" % (m, " + ".join(terms)))
    out.append("((__global float *)Ac)[COH_MG_ROWSUM_AT(planec) + q] = %s;" %
               " + ".join(rowsum_terms))
    out.append("}")
    return "\n".join(out)


# ---- The x-vectorised variants: LANES consecutive coarse x nodes per work item. ----
# Only the "regular" x indices of a level coarsened along x, those whose fine node and whose x
# neighbours' fine nodes are exactly 2 I (coh_mg_regular: all of an odd axis, all but the last two
# of an even one, whose last fine node n - 1 is odd), and every y and z index. Along x every
# partner offset b = m - 2 D is then a constant, so the fine values are stride-2 vector loads and
# the partner weights vector loads of a plane known per work item: along y and z (the same for all
# lanes) b = m - (f(J + D) - f(J)) as in the generic kernels, a uniform branch at most. The generic
# kernels do the x indices left (the host launches them on that box). A partner outside the coarse
# grid along x needs no mask: every term that reaches it multiplies a weight of a fine node outside
# the grid (stored 0) or a coupling toward one (stored 0) by finite loads (wrapped nodes or zero
# pads).
LANES = 16
VF = "float%d" % LANES


class VLoads(Loads):
    """Deduplicated stride-2 vector loads of fine planes at a fine offset."""

    def get(self, array, o):
        key = (array, o)
        if key not in self.names:
            var = "%s_%s" % (array, name(o))
            self.names[key] = var
            fn = "coh_mg_beven16" if array in BF16_PLANES else "coh_mg_even16"
            self.lines.append("const %s %s = %s(%s + base + %s);" % (VF, var, fn, array,
                                                                     offset_expr(o)))
        return self.names[key]


def vprologue(out):
    out.append("const int I0 = %d * (int)get_global_id(0), J = (int)get_global_id(1), "
               "K = (int)get_global_id(2);" % LANES)
    out.append("const int rx = coh_mg_regular(nx, mx, cx);")
    out.append("if (I0 >= rx || J >= my || K >= mz) return;")
    out.append("const int sy = nx, sz = nx * ny;")
    out.append("const int nf = nx * ny * nz, padf = COH_MG_PAD(nx, ny), planef = nf + 2 * padf;")
    out.append("const int nc = mx * my * mz, padc = COH_MG_PAD(mx, my), planec = nc + 2 * padc;")
    out.append("const int fx = 2 * I0, fy = coh_mg_fine_of(J, ny, cy), "
               "fz = coh_mg_fine_of(K, nz, cz);")
    out.append("const int base = padf + fx + sy * fy + sz * fz;")
    out.append("const int q = padc + I0 + mx * (J + my * K);")


def interp_kernel_v(kind):
    loads = VLoads()
    body = interp_body(loads, kind, True)
    out = []
    if kind == 7:
        out.append("/* coh_mg_interp7 on the regular nodes, %d x nodes per work item. */" % LANES)
        out.append("__kernel void coh_mg_interp7_v(__global const float *L, __global uchar *W, "
                   "int nx, int ny, int nz, int mx, int my, int mz, int cx, int cy, int cz) {")
    else:
        out.append("/* coh_mg_interp27 on the regular nodes, %d x nodes per work item. */" % LANES)
        out.append("__kernel void coh_mg_interp27_v(__global const ushort *Af, __global uchar *W, "
                   "int nx, int ny, int nz, int mx, int my, int mz, int cx, int cy, int cz) {")
    vprologue(out)
    stencil_pointers(out, kind, "L" if kind == 7 else "Af", excess=False)
    out.append("const int%d iv = COH_MG_LANES16 + I0;" % LANES)
    out.append("/* As in the generic kernel; fx = 2 I, so fx +- 1 is odd and fx - 1 < nx - 1. */")
    out.append("const int%d okx_m1 = iv >= 1, okx_p1 = 2 * iv + 1 < nx - 1;" % LANES)
    for axis, f, I, n, m_, c in AXES[1:]:
        for a in (-1, 1):
            out.append("const int%d ok%s_%s = (int%d)(-(int)(%s && %s + %d >= 0 && %s + %d < %s - 1 "
                       "&& ((%s + %d) & 1)));" % (LANES, axis, name((a,)), LANES, c, f, a, f, a, n,
                                                  f, a))
    out.extend(loads.lines)
    out.extend(body)
    for t in range(27):
        a = ((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1)
        out.append("coh_mg_wstore16(W + %d * planec + q, I0, rx, %s);" % (
            t, "(uchar16)(COH_MG_WONE)" if t == 13 else
            "convert_uchar16_sat_rte(w_%s * (float)COH_MG_WONE)" % name(a)))
    out.append("}")
    return "\n".join(out)


def kernel_v(kind):
    out = []
    if kind == 7:
        out.append("/* coh_mg_rap7 on the regular nodes, %d x nodes per work item. */" % LANES)
        out.append("__kernel void coh_mg_rap7_v(__global const float *L, __global const uchar *W, "
                   "__global const float *U, __global ushort *Ac, int nx, int ny, int nz, int mx, "
                   "int my, int mz, int cx, int cy, int cz) {")
    else:
        out.append("/* coh_mg_rap27 on the regular nodes, %d x nodes per work item. */" % LANES)
        out.append("__kernel void coh_mg_rap27_v(__global const ushort *Af, "
                   "__global const uchar *W, __global const float *U, __global ushort *Ac, int nx, "
                   "int ny, int nz, int mx, int my, int mz, int cx, int cy, int cz) {")
    vprologue(out)
    stencil_pointers(out, kind, "L" if kind == 7 else "Af")
    for t in range(27):  # column I of P
        a = ((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1)
        out.append("const %s %s = coh_mg_wload16(W + %d * planec + q);" % (VF, wname(a), t))
    out.append("/* f(J+D) - f(J) along y and z; +-99 (an out-of-range partner offset) outside the "
               "coarse grid. */")
    for axis, f, I, n, m_, c in AXES[1:]:
        out.append("const int sh%s_p1 = %s + 1 < %s ? coh_mg_fine_of(%s + 1, %s, %s) - %s : 99;" %
                   (axis, I, m_, I, n, c, f))
        out.append("const int sh%s_m1 = %s > 0 ? coh_mg_fine_of(%s - 1, %s, %s) - %s : -99;" %
                   (axis, I, I, n, c, f))
    diag_cache = {}
    shared = VLoads()  # the fine values, loaded once for all blocks
    if kind == 27:  # the diagonals, shared by the blocks below
        dl = shared
        for c in (-1, 0, 1):
            for b in (-1, 0, 1):
                for a in (-1, 0, 1):
                    entry27(dl, (a, b, c), (0, 0, 0), diag_cache)
        out.append("/* The fine diagonals (row sum less the off-diagonal entries). */")
        out.extend(dl.lines)
        for var, line in diag_cache.values():
            out.append(line.replace("const float", "const " + VF))
    emitted = len(shared.lines)
    blocks = []
    for D in UPPER:
        loads = shared
        partners = {}
        terms = []
        for (ax, sx) in PAIRS[D[0]]:
            for (ay, sy) in PAIRS[D[1]]:
                for (az, sz) in PAIRS[D[2]]:
                    s = (sx, sy, sz)
                    if kind == 7 and sum(1 for v in s if v) > 1:
                        continue
                    i = (ax, ay, az)
                    m = add(i, s)
                    if m not in partners:
                        bx = m[0] - 2 * D[0]
                        assert abs(bx) <= 1
                        by = "%d" % m[1] if D[1] == 0 else "%d - shy_%s" % (m[1], name((D[1],)))
                        bz = "%d" % m[2] if D[2] == 0 else "%d - shz_%s" % (m[2], name((D[2],)))
                        qoff = "".join([" + %d" % D[0]] if D[0] else []) + \
                            "".join([" + %d * mx" % D[1]] if D[1] else []) + \
                            "".join([" + %d * mx * my" % D[2]] if D[2] else [])
                        partners[m] = ("v_%s" % name(m), "const %s v_%s = coh_mg_wget16(W, planec, "
                                       "q%s, %d, %s, %s);" % (VF, name(m), qoff, bx, by, bz))
                    if kind == 7:
                        e = entry7(loads, i, s)
                    elif s == (0, 0, 0):
                        e = diag_cache[i][0]
                    else:
                        e = off27(loads, i, s)
                    terms.append("%s * %s * %s" % (wname(i), e, partners[m][0]))
        blocks.append("{ /* A_c(I, I + (%d, %d, %d)) */" % D)
        blocks.extend(line for _, line in partners.values())
        blocks.append("coh_mg_bstore16(Ac + %d * planec + q, I0, rx, %s);" % (tindex(D) - 14,
                                                                             " + ".join(terms)))
        blocks.append("}")
    out.extend(shared.lines[emitted:])
    out.extend(blocks)
    loads = VLoads()
    rowsum_terms = []
    for c in (-1, 0, 1):
        for b in (-1, 0, 1):
            for a in (-1, 0, 1):
                o = (a, b, c)
                rowsum_terms.append("%s * %s" % (wname(o), loads.get("U", o)))
    out.extend(loads.lines)
    out.append("coh_mg_fstore16((__global float *)Ac + COH_MG_ROWSUM_AT(planec) + q, I0, rx, %s);"
               % " + ".join(rowsum_terms))
    out.append("}")
    return "\n".join(out)


HEADER = '''/* Generated by tools/gen_mg_rap.py: do not edit; regenerate and clang-format instead.
 *
 * The multigrid plan's set-up kernels, one work item per coarse node, as straight-line code (see
 * the generator's docstring): the black-box interpolation weights W of a coarse level (27 planes,
 * kernels/diffusion_mg_common.cl) and the Galerkin coarse operators A_c = P^T A P with that P. The
 * row sum of A_c is P^T U with U = A (P 1) computed beforehand in the flux form (ops mg_prolong,
 * mg_residual7f/27), so that it keeps the small absorption and boundary terms exactly although
 * the stored P 1 differs from 1 by the weights' rounding. Twins in host/diffusion/multigrid_interp_ref.c and
 * multigrid_rap_ref.c. */
#include "diffusion_mg_common.cl"

'''

if __name__ == "__main__":
    with open(sys.argv[1], "w") as f:
        f.write(HEADER + "\n\n".join([interp_kernel(7), interp_kernel(27), kernel(7), kernel(27),
                                       interp_kernel_v(7), interp_kernel_v(27), kernel_v(7),
                                       kernel_v(27)]) + "\n")

#!/usr/bin/env python3
"""Generate kernels/diffusion_mg_rap.cl: the Galerkin coarse-operator kernels of the multigrid
plan as straight-line code (docs/diffusion-solver.md).

A_c(I, I+D) = sum_i sum_s P(i, I) a(i, i+s) P(i+s, I+D), with P the black-box interpolation
stored per coarse node as W_I[a] = P(v(I)+a, I), a in {-1,0,1}^3 (v(I): the virtual position 2I
per coarsened axis, I otherwise; kernels/diffusion_mg_common.cl). Per axis only a few (offset a
of the fine node from v(I), step s) pairs can contribute: for D_d = 0 the 7 pairs with a, a+s in
{-1,0,1}; for D_d = +1 the 3 with a in {0,1}, a+s in {1,2} (mirrored for -1). The partner weight
is W_{I+D}[b] with b = a + s - 2 D per coarsened axis (a + s - D otherwise), looked up with a
bounds check (coh_mg_wget); boundaries, uncoarsened axes and the last node of an even axis only
zero some weights, so the same terms serve every coarse node. Arrays are padded (COH_MG_PAD) so
that every load is in bounds (a step of +2 from v(I) is clamped to 2 nodes past the grid); the
loads a zero weight multiplies are finite. Usage: gen_mg_rap.py OUTPUT (then clang-format -i
OUTPUT)."""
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
    for v, axis, stride in ((o[0], "x", ""), (o[1], "y", " * sy"), (o[2], "z", " * sz")):
        if not v:
            continue
        amount = "o%s2" % axis if v == 2 else "%d" % v
        parts.append(amount + stride if stride else amount)
    return " + ".join(parts) if parts else "0"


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
                src = loads.get("ex", o) if kind == 7 else loads.get("a13", o)
                rowsum_terms.append("%s * %s" % (wname(o), src))

    out = []
    if kind == 7:
        out.append("/* From the finest level: four padded planes (links to +x, +y, +z, and the "
                   "diagonal excess). */")
        out.append("__kernel void coh_mg_rap7(__global const float *L, __global const float *W, "
                   "__global float *Ac, int nx, int ny, int nz, int mx, int my, int mz, int cx, "
                   "int cy, int cz) {")
    else:
        out.append("/* From a 27-point level: 14 padded planes. */")
        out.append("__kernel void coh_mg_rap27(__global const float *Af, __global const float *W, "
                   "__global float *Ac, int nx, int ny, int nz, int mx, int my, int mz, int cx, "
                   "int cy, int cz) {")
    out.append("const int I = (int)get_global_id(0), J = (int)get_global_id(1), "
               "K = (int)get_global_id(2);")
    out.append("if (I >= mx || J >= my || K >= mz) return;")
    out.append("const int sy = nx, sz = nx * ny;")
    out.append("const int nf = nx * ny * nz, padf = COH_MG_PAD(nx, ny), planef = nf + 2 * padf;")
    out.append("const int nc = mx * my * mz, padc = COH_MG_PAD(mx, my), planec = nc + 2 * padc;")
    out.append("const int fx = coh_mg_virtual(I, cx), fy = coh_mg_virtual(J, cy), "
               "fz = coh_mg_virtual(K, cz);")
    out.append("const int base = padf + fx + sy * fy + sz * fz;")
    out.append("const int q = padc + I + mx * (J + my * K);")
    if kind == 7:
        out.append("__global const float *lx = L, *ly = L + planef, *lz = L + 2 * planef, "
                   "*ex = L + 3 * planef;")
    else:
        for m in range(14):
            out.append("__global const float *a%d = Af + %d * planef;" % (m, m))
    # column I of P
    for t in range(27):
        a = ((t % 3) - 1, (t // 3) % 3 - 1, t // 9 - 1)
        out.append("const float %s = W[%d * planec + q];" % (wname(a), t))
    # per-axis partner offsets b; an out-of-range value (9) marks a neighbour outside the grid
    for axis, I, m_, c in (("x", "I", "mx", "cx"), ("y", "J", "my", "cy"), ("z", "K", "mz", "cz")):
        for (ax_, Dd, md) in sorted(per_axis_b):
            if ax_ != axis:
                continue
            var = "b%s_%s_%s" % (axis, name((Dd,)), name((md,)))
            if Dd == 0:
                out.append("const int %s = %d;" % (var, md))
            else:
                inside = ("%s + 1 < %s" % (I, m_)) if Dd > 0 else ("%s > 0" % I)
                out.append("const int %s = %s ? (%s ? %d : %d) : 9;" %
                           (var, inside, c, md - 2 * Dd, md - Dd))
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
    body = list(loads.lines)
    for var, line in diag_cache.values():
        body.append(line)
    text = "\n".join(body)
    for axis, f, n in (("x", "fx", "nx"), ("y", "fy", "ny"), ("z", "fz", "nz")):
        if "o%s2" % axis in text:
            out.append("const int o%s2 = min(%s + 2, %s + 1) - %s;" % (axis, f, n, f))
    out.extend(body)
    for m, terms in sums:
        out.append("Ac[%d * planec + q] = %s;" % (m, " + ".join(terms)))
    out.append("Ac[13 * planec + q] = %s;" % " + ".join(rowsum_terms))
    out.append("}")
    return "\n".join(out)


HEADER = '''/* Generated by tools/gen_mg_rap.py: do not edit; regenerate and clang-format instead.
 *
 * Galerkin coarse operators A_c = P^T A P of the multigrid plan, one work item per coarse node,
 * with P the black-box interpolation of the coarse level's weights W, as straight-line code over
 * the (offset, step) pairs that can contribute (see the generator's docstring). The row sum of A_c is P^T (the fine row sums), summed directly so that it keeps
 * the small absorption and boundary terms exactly. Twins in host/diffusion/multigrid_rap_ref.c. */
#include "diffusion_mg_common.cl"

'''

if __name__ == "__main__":
    with open(sys.argv[1], "w") as f:
        f.write(HEADER + kernel(7) + "\n\n" + kernel(27) + "\n")

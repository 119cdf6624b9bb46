# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Kernels of lines3d.ordering: the pen-up ordering's local search (2-opt, or-opt and iterated local
search with a seeded xorshift64*, so the result is deterministic)."""
import numpy as np

from libc.math cimport sqrt

ctypedef long long i64
ctypedef unsigned long long u64


# An order is perm (n,) of items (strokes) with flip (n,): item perm[t] is drawn t-th, from A[it] to
# B[it] (from B to A if flipped); pos is perm's inverse. Travel is the sum of the pen-up moves between
# consecutive items, plus the move from the pen to the first one if there is a pen.


cdef struct Tour:
    const double *A
    const double *B
    i64 *perm
    unsigned char *flip
    i64 *pos
    Py_ssize_t n
    double penx
    double peny
    bint has_pen
    const i64 *nbr  # (n, k) row-major: each item's neighbours, -1 pads
    Py_ssize_t k
    unsigned char *active  # (n,) items to look at, and the stack (n,) of them
    i64 *stack
    i64 *touched  # (8,) items whose links a move changed
    i64 *tmp_p  # (n,) scratch of _relocate
    unsigned char *tmp_f


cdef inline void _sxy(const Tour *t, Py_ssize_t i, double *x, double *y) noexcept nogil:
    """The start of the item at position i."""
    cdef i64 it = t.perm[i]
    if t.flip[i]:
        x[0], y[0] = t.B[2 * it], t.B[2 * it + 1]
    else:
        x[0], y[0] = t.A[2 * it], t.A[2 * it + 1]


cdef inline void _exy(const Tour *t, Py_ssize_t i, double *x, double *y) noexcept nogil:
    """The end of the item at position i."""
    cdef i64 it = t.perm[i]
    if t.flip[i]:
        x[0], y[0] = t.A[2 * it], t.A[2 * it + 1]
    else:
        x[0], y[0] = t.B[2 * it], t.B[2 * it + 1]


cdef inline double _d(double ax, double ay, double bx, double by) noexcept nogil:
    return sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by))


cdef double _cost(const Tour *t) noexcept nogil:
    """The travel of the order."""
    cdef Py_ssize_t i
    cdef double c = 0.0, sx, sy, ex, ey
    if t.n and t.has_pen:
        _sxy(t, 0, &sx, &sy)
        c += _d(t.penx, t.peny, sx, sy)
    for i in range(1, t.n):
        _exy(t, i - 1, &ex, &ey)
        _sxy(t, i, &sx, &sy)
        c += _d(ex, ey, sx, sy)
    return c


cdef void _reverse(Tour *t, Py_ssize_t i, Py_ssize_t j) noexcept nogil:
    """Reverse positions i..j, flipping each item."""
    cdef Py_ssize_t lo = i, hi = j, s
    cdef i64 p
    cdef unsigned char f
    while lo < hi:
        p = t.perm[lo]
        t.perm[lo] = t.perm[hi]
        t.perm[hi] = p
        f = t.flip[lo]
        t.flip[lo] = not t.flip[hi]
        t.flip[hi] = not f
        lo += 1
        hi -= 1
    if lo == hi:
        t.flip[lo] = not t.flip[lo]
    for s in range(i, j + 1):
        t.pos[t.perm[s]] = s


cdef void _relocate(Tour *t, Py_ssize_t i, Py_ssize_t j, Py_ssize_t u, bint rev) noexcept nogil:
    """Move positions i..j to just after position u (u = -1: to the front), reversed if ``rev``."""
    cdef Py_ssize_t n = t.n, m = 0, s, r, q
    if u == -1:
        for r in range(j - i + 1):
            s = j - r if rev else i + r
            t.tmp_p[m] = t.perm[s]
            t.tmp_f[m] = (t.flip[s] != 0) != rev
            m += 1
    for q in range(n):
        if i <= q <= j:
            continue
        t.tmp_p[m] = t.perm[q]
        t.tmp_f[m] = t.flip[q]
        m += 1
        if q == u:
            for r in range(j - i + 1):
                s = j - r if rev else i + r
                t.tmp_p[m] = t.perm[s]
                t.tmp_f[m] = (t.flip[s] != 0) != rev
                m += 1
    for q in range(n):
        t.perm[q] = t.tmp_p[q]
        t.flip[q] = t.tmp_f[q]
        t.pos[t.perm[q]] = q


cdef inline Py_ssize_t _touch(Tour *t, Py_ssize_t m, Py_ssize_t q) noexcept nogil:
    """Record the item at position q (if there is one) in touched[m]; return the new count."""
    if 0 <= q < t.n:
        t.touched[m] = t.perm[q]
        return m + 1
    return m


cdef Py_ssize_t _try_item(Tour *t, i64 a) noexcept nogil:
    """Apply the first improving 2-opt or or-opt move around item ``a``; return how many items it
    wrote to ``touched`` (the ends of the changed links), 0 when no move improves."""
    cdef Py_ssize_t n = t.n, p = t.pos[a], q, lo, hi, i, j, kk, L, side, end, u, v, m
    cdef int form, rev
    cdef i64 c, e_it
    cdef double eps = 1e-9, sx, sy, ex, ey, lx, ly, rx, ry, ax, ay, bx, by, delta, gain, base, ins
    cdef bint has_l, has_r, hl, hr
    for kk in range(t.k):
        c = t.nbr[a * t.k + kk]
        if c < 0:
            break
        q = t.pos[c]
        lo, hi = min(p, q), max(p, q)
        for form in range(2):
            if form == 0:
                i, j = lo + 1, hi
            else:
                i, j = lo, hi - 1
            if i > j:
                continue
            _sxy(t, i, &sx, &sy)
            _exy(t, j, &ex, &ey)
            delta = 0.0
            if i > 0 or t.has_pen:
                if i > 0:
                    _exy(t, i - 1, &lx, &ly)
                else:
                    lx, ly = t.penx, t.peny
                delta += _d(lx, ly, ex, ey) - _d(lx, ly, sx, sy)
            if j + 1 < n:
                _sxy(t, j + 1, &rx, &ry)
                delta += _d(sx, sy, rx, ry) - _d(ex, ey, rx, ry)
            if delta < -eps:
                m = _touch(t, 0, i - 1)
                m = _touch(t, m, i)
                m = _touch(t, m, j)
                m = _touch(t, m, j + 1)
                _reverse(t, i, j)
                return m
    for L in range(1, 4):
        for side in range(2):
            if L == 1 and side == 1:
                continue
            if side == 0:
                i, j = p, p + L - 1
            else:
                i, j = p - L + 1, p
            if i < 0 or j >= n or L >= n:
                continue
            _sxy(t, i, &sx, &sy)
            _exy(t, j, &ex, &ey)
            has_l = i > 0 or t.has_pen
            if i > 0:
                _exy(t, i - 1, &lx, &ly)
            else:
                lx, ly = t.penx, t.peny
            has_r = j + 1 < n
            rx, ry = 0.0, 0.0
            if has_r:
                _sxy(t, j + 1, &rx, &ry)
            gain = 0.0
            if has_l:
                gain += _d(lx, ly, sx, sy)
            if has_r:
                gain += _d(ex, ey, rx, ry)
            if has_l and has_r:
                gain -= _d(lx, ly, rx, ry)
            if gain <= eps:
                continue
            for end in range(2):
                e_it = t.perm[i] if end == 0 else t.perm[j]
                for kk in range(t.k):
                    c = t.nbr[e_it * t.k + kk]
                    if c < 0:
                        break
                    q = t.pos[c]
                    if i <= q <= j:
                        continue
                    for u in range(q - 1, q + 1):
                        if u < -1 or i - 1 <= u <= j:
                            continue
                        v = u + 1
                        hl = u >= 0 or t.has_pen
                        if u >= 0:
                            _exy(t, u, &ax, &ay)
                        else:
                            ax, ay = t.penx, t.peny
                        hr = v < n
                        bx, by = 0.0, 0.0
                        if hr:
                            _sxy(t, v, &bx, &by)
                        base = _d(ax, ay, bx, by) if hl and hr else 0.0
                        for rev in range(2):
                            if rev == 0:
                                ins = (_d(ax, ay, sx, sy) if hl else 0.0) + (_d(ex, ey, bx, by) if hr else 0.0)
                            else:
                                ins = (_d(ax, ay, ex, ey) if hl else 0.0) + (_d(sx, sy, bx, by) if hr else 0.0)
                            if ins - base - gain < -eps:
                                m = _touch(t, 0, i - 1)
                                m = _touch(t, m, i)
                                m = _touch(t, m, j)
                                m = _touch(t, m, j + 1)
                                m = _touch(t, m, u)
                                m = _touch(t, m, v)
                                _relocate(t, i, j, u, rev == 1)
                                return m
    return 0


cdef void _local_search(Tour *t) noexcept nogil:
    """Try the active items, last first, until no move improves; a move reactivates the items at
    the links it changed (and the item tried)."""
    cdef Py_ssize_t sp = 0, m, s
    cdef i64 a, b
    for a in range(t.n):
        if t.active[a]:
            t.stack[sp] = a
            sp += 1
    while sp > 0:
        sp -= 1
        a = t.stack[sp]
        t.active[a] = False
        m = _try_item(t, a)
        if m > 0:
            for s in range(m):
                b = t.touched[s]
                if not t.active[b]:
                    t.active[b] = True
                    t.stack[sp] = b
                    sp += 1
            if not t.active[a]:
                t.active[a] = True
                t.stack[sp] = a
                sp += 1


cdef inline u64 _next(u64 *state) noexcept nogil:
    """xorshift64* step: advances ``state`` in place and returns a 64-bit output."""
    cdef u64 x = state[0]
    x ^= x >> 12
    x ^= x << 25
    x ^= x >> 27
    state[0] = x
    return x * <u64>0x2545F4914F6CDD1D


cdef void _copy_order(const i64 *perm, const unsigned char *flip, i64 *to_perm, unsigned char *to_flip,
                      Py_ssize_t n) noexcept nogil:
    cdef Py_ssize_t q
    for q in range(n):
        to_perm[q] = perm[q]
        to_flip[q] = flip[q]


cdef void _kicks(Tour *t, i64 kicks, u64 seed, i64 *bperm, unsigned char *bflip) noexcept nogil:
    """A local search, then ``kicks`` rounds of a random swap of two adjacent runs (each at most 50
    items) followed by a local search, keeping a round only if it shortens the travel. ``bperm``,
    ``bflip``: (n,) scratch for the best order so far."""
    cdef Py_ssize_t n = t.n, w, src, q, r
    cdef Py_ssize_t p1, p2, p3, span
    cdef Py_ssize_t marks[6]
    cdef double best, c
    cdef u64 state
    cdef i64 kick
    _local_search(t)
    if n < 8 or kicks <= 0:
        return
    best = _cost(t)
    _copy_order(t.perm, t.flip, bperm, bflip, n)
    state = seed if seed != 0 else 1
    span = min(50, n // 3)
    for kick in range(kicks):
        p1 = 1 + <Py_ssize_t>(_next(&state) % <u64>(n - 3))
        p2 = min(p1 + 1 + <Py_ssize_t>(_next(&state) % <u64>span), n - 1)
        p3 = min(p2 + 1 + <Py_ssize_t>(_next(&state) % <u64>span), n)
        w = p1
        for src in range(p2, p3):
            t.perm[w] = bperm[src]
            t.flip[w] = bflip[src]
            w += 1
        for src in range(p1, p2):
            t.perm[w] = bperm[src]
            t.flip[w] = bflip[src]
            w += 1
        for q in range(p1, p3):
            t.pos[t.perm[q]] = q
        marks[0], marks[1], marks[2] = p1 - 1, p1, p1 + p3 - p2 - 1
        marks[3], marks[4], marks[5] = p1 + p3 - p2, p3 - 1, p3
        for r in range(6):
            if 0 <= marks[r] < n:
                t.active[t.perm[marks[r]]] = True
        _local_search(t)
        c = _cost(t)
        if c < best - 1e-9:
            best = c
            _copy_order(t.perm, t.flip, bperm, bflip, n)
        else:
            _copy_order(bperm, bflip, t.perm, t.flip, n)
            for q in range(n):
                t.pos[t.perm[q]] = q


def ils(const double[:, ::1] A, const double[:, ::1] B, i64[::1] perm, unsigned char[::1] flip, double penx,
        double peny, bint has_pen, const i64[:, ::1] nbr, i64 kicks, u64 seed):
    """Iterated local search of the order ``perm`` (n,), ``flip`` (n,) (improved in place) of items
    drawn from A[it] to B[it] (n, 2): 2-opt and or-opt (runs of 1-3 items, either way round) over each
    item's neighbours ``nbr`` (n, k; -1 pads), then ``kicks`` random swaps of two adjacent runs, each
    followed by a local search and kept if it shortens the travel (from the pen (penx, peny) if
    ``has_pen``). ``seed``: the xorshift64* state (0 counts as 1)."""
    cdef Py_ssize_t n = perm.shape[0], q
    if n == 0:
        return
    pos_a = np.empty(n, np.int64)
    stack_a = np.empty(n, np.int64)
    touched_a = np.empty(8, np.int64)
    tmp_p_a = np.empty(n, np.int64)
    bperm_a = np.empty(n, np.int64)
    active_a = np.ones(n, np.uint8)
    tmp_f_a = np.empty(n, np.uint8)
    bflip_a = np.empty(n, np.uint8)
    cdef i64[::1] pos = pos_a, stack = stack_a, touched = touched_a, tmp_p = tmp_p_a, bperm = bperm_a
    cdef unsigned char[::1] active = active_a, tmp_f = tmp_f_a, bflip = bflip_a
    cdef Tour t
    t.A, t.B = &A[0, 0], &B[0, 0]
    t.perm, t.flip, t.pos, t.n = &perm[0], &flip[0], &pos[0], n
    t.penx, t.peny, t.has_pen = penx, peny, has_pen
    t.nbr, t.k = &nbr[0, 0], nbr.shape[1]
    t.active, t.stack, t.touched, t.tmp_p, t.tmp_f = &active[0], &stack[0], &touched[0], &tmp_p[0], &tmp_f[0]
    with nogil:
        for q in range(n):
            t.pos[t.perm[q]] = q
        _kicks(&t, kicks, seed, &bperm[0], &bflip[0])

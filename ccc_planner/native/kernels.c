/* The native twins of the innermost vectorised loops, lane by lane in C (see __init__.py):
 *
 *   arcs          <->  ccc_planner.ccc.arcs_at          the arcs of CCC family members at k (paper Sections 4, 5)
 *   family_candidates <-> the numpy steps of ccc_planner.search.solve_families after the cut points: the
 *                      intervals, exact end matches, poles approached, brackets subdivided and root-found by
 *                      regula falsi (search.regula_falsi) (paper Section 6)
 *   pairs_within_reach <-> ccc_planner.separation.pairs_within_reach  the fleet separation's pair search
 *
 * The first two perform the floating-point operations of their numpy twins in the same order through the same libm
 * functions, so the results are bit-identical where numpy's float64 sin, cos, atan2, asin, sqrt and hypot are
 * libm's (machines without numpy's AVX-512 loops; elsewhere they agree to round-off); compiled with
 * -ffp-contract=off so that no a * b + c is fused.  The pair search returns, like its twin, every pair within
 * reach and maybe a few a hair farther (not the same few: the caller's exact bounds decide, so the separation is
 * the same).  test/test_native_parity.py checks each pair.  Only the Python C API and the buffer protocol are
 * used: no numpy headers are needed to build it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

/* the family fields a member needs, in the order of FIELDS in ccc_planner/ccc.py */
enum { R1, R3, NX, NY, A_BAR, C_BAR, PSI, COS_ALPHA, SIN_ALPHA, COS_BETA, SIN_BETA, ABS_R1, ABS_R3,
       SIGN_R1, SIGN_R3, PSI_B_BAR, TOUCH, N_FIELDS };
/* the arcs of a member, in the order of ccc_planner.ccc.MemberArcs */
enum { W1X, W1Y, W3X, W3Y, KAPPA2, PHI1, PHI2, PHI3, LEN1, LEN2, LEN3, LENGTH, N_ARCS };

/* ccc_planner.tolerances (and 2 pi, pi / 3), passed in by the caller: one home for tolerances */
typedef struct {
    double two_pi, pi_3, angle_snap, cos_k_zero, root_tol_fraction, two_ulps, bracket_floor;
    double curvature_limit_slack, loop_margin, poles[3];
    double top; /* two_pi - angle_snap */
} Constants;

typedef struct {
    const double *field[N_FIELDS];
    const unsigned char *exists;
    Py_ssize_t count;
} Families;

static inline double nan_min(double a, double b) { return (a != a || b != b) ? NAN : (a < b ? a : b); }
static inline double nan_max(double a, double b) { return (a != a || b != b) ? NAN : (a > b ? a : b); }
/* numpy's sign: -1, 0 or 1, nan for nan */
static inline double sign_of(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x)); }

/* ccc._unsigned_from_half_turn */
static inline double unsigned_from_half_turn(double angle, const Constants *c)
{
    const double a = angle + (angle < 0.0 ? c->two_pi : 0.0);
    return (a < c->angle_snap || a > c->top) ? 0.0 : a;
}

/* ccc._cos_sin: cos and sin of k, or of k = pole + offset at full relative precision near the pole */
static inline void cos_sin(double k, double offset, int has_offset, const Constants *c, double *ck, double *sk)
{
    if (has_offset) {
        const double sign = sin(k) > 0.0 ? 1.0 : -1.0;
        *ck = -sign * sin(offset);
        *sk = sign * cos(offset);
        return;
    }
    double cosine = cos(k);
    if (fabs(cosine) < c->cos_k_zero)
        cosine = 0.0;
    const double sine = sin(k);
    *ck = cosine;
    *sk = cosine == 0.0 ? sign_of(sine) : sine;
}

/* ccc.arcs_at of one lane (family f at cos k, sin k): _normals, _middle_kappa, _terminal_arc_angles, _middle_arc */
static inline void member_arcs(const Families *fam, Py_ssize_t f, double ck, double sk, int loop1, int loop3,
                               const Constants *c, double *out)
{
    const double *const *g = fam->field;
    const double r1 = g[R1][f], r3 = g[R3][f], nx = g[NX][f], ny = g[NY][f];
    const double ab = g[A_BAR][f], cb = g[C_BAR][f], psi = g[PSI][f];
    const double abk = ab * ck, cbk = cb * ck;
    const double den1 = cb + abk, den3 = cb - abk;
    const double pbs = g[PSI_B_BAR][f] * sk;
    const double n1x = psi * (ab + cbk) / den1, n1y = pbs / den1;
    const double n3x = psi * (ab - cbk) / den3, n3y = pbs / den3;
    const double w1x = nx * n1x - ny * n1y, w1y = ny * n1x + nx * n1y;
    const double w3x = nx * n3x - ny * n3y, w3y = ny * n3x + nx * n3y;
    const double kappa2 = ck / (r1 * ck + psi * den1);
    const double ca = g[COS_ALPHA][f], sa = g[SIN_ALPHA][f], cbeta = g[COS_BETA][f], sbeta = g[SIN_BETA][f];
    const double rel1 = atan2(-(w1x * ca + w1y * sa), w1y * ca - w1x * sa);
    const double rel3 = atan2(-(w3x * cbeta + w3y * sbeta), w3y * cbeta - w3x * sbeta);
    double phi1 = unsigned_from_half_turn(g[SIGN_R1][f] * rel1, c);
    double phi3 = unsigned_from_half_turn(-g[SIGN_R3][f] * rel3, c);
    if (loop1 && phi1 == 0.0)
        phi1 = c->two_pi;
    if (loop3 && phi3 == 0.0)
        phi3 = c->two_pi;
    const double chl_x = 2.0 * cb + (r1 * n1x - r3 * n3x);
    const double chl_y = r1 * n1y - r3 * n3y;
    const double chx = nx * chl_x - ny * chl_y, chy = ny * chl_x + nx * chl_y;
    const double tx = w1y, ty = -w1x; /* the tangent at c1 */
    const double chord = hypot(chx, chy);
    const double dot = tx * chx + ty * chy;
    const double cross = tx * chy - ty * chx;
    const double sgn = kappa2 >= 0.0 ? 1.0 : -1.0;
    const double half = atan2(sgn * cross, dot);
    double phi2 = unsigned_from_half_turn(2.0 * half, c);
    const double abs_kappa = fabs(kappa2);
    const int forward = dot >= 0.0;
    const int is_short = (phi2 < c->pi_3) && forward;
    const double long_len = abs_kappa > 0.0 ? phi2 / abs_kappa : INFINITY;
    const double x = nan_min(0.5 * chord * abs_kappa, 1.0);
    const double asin_x = asin(x);
    const double asin_over_x = x < 1e-4 ? 1.0 + x * x / 6.0 : asin_x / x;
    double len2 = is_short ? chord * asin_over_x : long_len;
    const int straight = kappa2 == 0.0;
    if (straight)
        len2 = forward ? chord : INFINITY;
    if (is_short)
        phi2 = 2.0 * asin_x;
    const int touching = chord <= g[TOUCH][f];
    if (phi2 < c->angle_snap || straight || touching)
        phi2 = 0.0;
    if (touching)
        len2 = 0.0;
    const double len1 = g[ABS_R1][f] * phi1, len3 = g[ABS_R3][f] * phi3;
    double length = len1 + len2 + len3;
    if (!(fam->exists[f] && isfinite(length)))
        length = INFINITY;
    out[W1X] = w1x; out[W1Y] = w1y; out[W3X] = w3x; out[W3Y] = w3y; out[KAPPA2] = kappa2;
    out[PHI1] = phi1; out[PHI2] = phi2; out[PHI3] = phi3;
    out[LEN1] = len1; out[LEN2] = len2; out[LEN3] = len3; out[LENGTH] = length;
}

/* ---- arguments ---------------------------------------------------------------------------------------- */

typedef struct {
    Py_buffer views[16];
    int held;
} Held;

static void release_all(Held *h)
{
    while (h->held > 0)
        PyBuffer_Release(&h->views[--h->held]);
}

/* a C-contiguous buffer of doubles ("d") or bools ("?") of exactly n items (n < 0: any), or NULL (None allowed) */
static const void *buffer_of(Held *h, PyObject *obj, const char *format, Py_ssize_t n, int writable, int allow_none,
                             const char *name, Py_ssize_t *count)
{
    if (obj == Py_None && allow_none)
        return NULL;
    Py_buffer *view = &h->views[h->held];
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return NULL;
    h->held++;
    const Py_ssize_t size = format[0] == 'd' ? (Py_ssize_t)sizeof(double) : 1;
    if (view->format == NULL || strcmp(view->format, format) != 0 || view->itemsize != size) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous buffer of format '%s'", name, format);
        return NULL;
    }
    if (n > PY_SSIZE_T_MAX / size) {
        PyErr_Format(PyExc_OverflowError, "%s: %zd items is too many", name, n);
        return NULL;
    }
    if (n >= 0 && view->len != n * size) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd items, got %zd", name, n, view->len / size);
        return NULL;
    }
    if (count)
        *count = view->len / size;
    return view->buf ? view->buf : (const void *)"";
}

/* the stacked family fields (rows, G) float64, the row of each field the kernels read, exists (G,) bool */
static int families_of(Held *h, PyObject *stacked, PyObject *rows, PyObject *exists, Families *fam)
{
    if (!(fam->exists = buffer_of(h, exists, "?", fam->count, 0, 0, "exists", NULL)))
        return -1;
    if (!PyTuple_Check(rows) || PyTuple_GET_SIZE(rows) != N_FIELDS) {
        PyErr_Format(PyExc_ValueError, "fields: expected a tuple of %d row indices", N_FIELDS);
        return -1;
    }
    Py_ssize_t items;
    const double *base = buffer_of(h, stacked, "d", -1, 0, 0, "stacked", &items);
    if (base == NULL)
        return -1;
    const Py_ssize_t count = fam->count;
    const Py_ssize_t available = count ? items / count : 0;
    if (count && items % count != 0) {
        PyErr_SetString(PyExc_ValueError, "stacked: its size is not a multiple of the number of families");
        return -1;
    }
    for (int j = 0; j < N_FIELDS; j++) {
        const Py_ssize_t row = PyLong_AsSsize_t(PyTuple_GET_ITEM(rows, j));
        if (row == -1 && PyErr_Occurred())
            return -1;
        if (count && (row < 0 || row >= available)) {
            PyErr_Format(PyExc_ValueError, "fields[%d] = %zd is not a row of stacked", j, row);
            return -1;
        }
        fam->field[j] = base + row * count;
    }
    return 0;
}

#define CONSTANTS_FORMAT "(dddddddddddd)"
#define CONSTANTS_ARGS(c) &(c).two_pi, &(c).pi_3, &(c).angle_snap, &(c).cos_k_zero, &(c).root_tol_fraction, \
    &(c).two_ulps, &(c).bracket_floor, &(c).curvature_limit_slack, &(c).loop_margin, &(c).poles[0], &(c).poles[1], \
    &(c).poles[2]

/* ---- arcs --------------------------------------------------------------------------------------------- */

PyDoc_STRVAR(arcs_doc,
"arcs(stacked, fields, exists, count, rep, k, offset, loop1, loop3, out, constants)\n\n"
"ccc_planner.ccc.arcs_at of n = count * rep lanes into out (12, n) float64: ``stacked`` the family fields\n"
"(rows, count) float64, ``fields`` the row of each field (ccc.NATIVE_FIELDS), ``exists`` (count,) bool; lane i is\n"
"family i // rep at k[i] (radians), or at k[i] + offset[i] from the straight limit k[i] when ``offset`` is\n"
"given; ``loop1``, ``loop3``: (n,) bool or None; ``constants``: ccc.NATIVE_CONSTANTS.");

static PyObject *arcs(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *stacked, *rows, *exists, *k_obj, *offset_obj, *loop1_obj, *loop3_obj, *out_obj;
    Families fam;
    Py_ssize_t rep;
    Constants c;
    if (!PyArg_ParseTuple(args, "OOOnnOOOOO" CONSTANTS_FORMAT, &stacked, &rows, &exists, &fam.count, &rep, &k_obj,
                          &offset_obj, &loop1_obj, &loop3_obj, &out_obj, CONSTANTS_ARGS(c)))
        return NULL;
    c.top = c.two_pi - c.angle_snap;
    if (fam.count < 0 || rep < 1) {
        PyErr_SetString(PyExc_ValueError, "arcs: count must be >= 0 and rep >= 1");
        return NULL;
    }
    if (fam.count && rep > PY_SSIZE_T_MAX / N_ARCS / fam.count) {
        PyErr_SetString(PyExc_OverflowError, "arcs: count * rep lanes is too many");
        return NULL;
    }
    const Py_ssize_t n = fam.count * rep;
    Held h = {.held = 0};
    PyObject *result = NULL;
    const double *k, *offset;
    const unsigned char *loop1, *loop3;
    double *out;
    if (families_of(&h, stacked, rows, exists, &fam) < 0
        || !(k = buffer_of(&h, k_obj, "d", n, 0, 0, "k", NULL))
        || (!(offset = buffer_of(&h, offset_obj, "d", n, 0, 1, "offset", NULL)) && PyErr_Occurred())
        || (!(loop1 = buffer_of(&h, loop1_obj, "?", n, 0, 1, "loop1", NULL)) && PyErr_Occurred())
        || (!(loop3 = buffer_of(&h, loop3_obj, "?", n, 0, 1, "loop3", NULL)) && PyErr_Occurred())
        || !(out = (double *)buffer_of(&h, out_obj, "d", N_ARCS * n, 1, 0, "out", NULL)))
        goto done;
    Py_BEGIN_ALLOW_THREADS
    double lane[N_ARCS];
    for (Py_ssize_t i = 0; i < n; i++) {
        double ck, sk;
        cos_sin(k[i], offset ? offset[i] : 0.0, offset != NULL, &c, &ck, &sk);
        member_arcs(&fam, rep == 1 ? i : i / rep, ck, sk, loop1 ? loop1[i] : 0, loop3 ? loop3[i] : 0, &c, lane);
        for (int j = 0; j < N_ARCS; j++)
            out[j * n + i] = lane[j];
    }
    Py_END_ALLOW_THREADS
    result = Py_NewRef(Py_None);
done:
    release_all(&h);
    return result;
}

/* ---- regula falsi ------------------------------------------------------------------------------------- */

/* the arcs at k = pole + offset (the evaluation of every candidate: ccc.evaluate with an offset) */
static inline void arcs_near(const Families *fam, Py_ssize_t f, double pole, double offset, int loop1, int loop3,
                             const Constants *c, double *out)
{
    double ck, sk;
    cos_sin(pole, offset, 1, c, &ck, &sk);
    member_arcs(fam, f, ck, sk, loop1, loop3, c, out);
}

/* search.regula_falsi of one lane of family f (the vectorised loop keeps a converged lane's offset until every lane
 * has converged, and evaluates it there again: the same final offset and arcs) */
static void regula_falsi_lane(const Families *fam, Py_ssize_t f, double pole, double a, double b, double fa,
                              double fb, int loop1, int loop3, double target, double ftol, const Constants *c,
                              double *offset_out, double *arcs_out)
{
    const int square = a == 0.0 || b == 0.0;
    if (square) {
        a = a * fabs(a);
        b = b * fabs(b);
    }
    const double root_tol = c->root_tol_fraction * ftol;
    double offset = 0.0;
    for (int it = 0; it < 200; it++) {
        const double denom = fb - fa;
        const double half = 0.5 * (a + b);
        const double rf = denom != 0 ? (a * fb - b * fa) / denom : half;
        const double cc = (it % 8 != 7 && rf > nan_min(a, b) && rf < nan_max(a, b)) ? rf : half;
        offset = square ? copysign(sqrt(fabs(cc)), cc) : cc;
        arcs_near(fam, f, pole, offset, loop1, loop3, c, arcs_out);
        const double fc = arcs_out[LENGTH] - target;
        const int collapsed = fabs(b - a) <= nan_max(c->two_ulps * fabs(cc), c->bracket_floor);
        if (fabs(fc) <= root_tol || collapsed)
            break;
        const int cross = sign_of(fc) != sign_of(fb);
        double weight = 1.0 - fc / fb;
        weight = weight > 0.0 ? weight : 0.5;
        if (cross) {
            a = b;
            fa = fb;
        } else {
            fa = fa * weight;
        }
        b = cc;
        fb = fc;
    }
    *offset_out = offset;
}

/* ---- the search of the families from their cut points ---------------------------------------------------- */

typedef struct {
    char *data;
    Py_ssize_t size, capacity; /* bytes */
} Bytes;

static int append_bytes(Bytes *v, const void *item, Py_ssize_t size)
{
    if (v->size + size > v->capacity) {
        Py_ssize_t capacity = v->capacity ? 2 * v->capacity : 4096;
        while (capacity < v->size + size)
            capacity *= 2;
        char *data = PyMem_RawRealloc(v->data, (size_t)capacity);
        if (data == NULL)
            return -1;
        v->data = data;
        v->capacity = capacity;
    }
    memcpy(v->data + v->size, item, (size_t)size);
    v->size += size;
    return 0;
}

/* one candidate member: its family, straight limit and offset (radians), loop flags and arcs */
typedef struct {
    Py_ssize_t family;
    double pole, offset;
    unsigned char loop1, loop3;
    double arcs[N_ARCS];
} Candidate;

/* an interval's state after its ends are evaluated (search.solve_families, per family row and interval) */
typedef struct {
    double pole, off_lo, off_hi, f_lo, f_hi;
    unsigned char ok, loop1, loop3;
} Interval;

static inline int finite_opposite(double x, double y)
{
    return isfinite(x) && isfinite(y) && sign_of(x) * sign_of(y) < 0;
}

PyDoc_STRVAR(family_candidates_doc,
"family_candidates(stacked, fields, exists, pts, target, r_min, ftol, fractions, constants)\n"
"    -> (family, pole, offset, loop1, loop3, arcs) as bytes\n\n"
"ccc_planner.search.native_family_candidates: the candidate members of length target[f] (metres) of each family f\n"
"(``stacked`` as for arcs, one family per row of the sorted cut points ``pts`` (F, P) radians; ``r_min``, ``ftol``\n"
"(F,) metres; ``fractions`` where brackets are subdivided): exact matches at the low ends of the intervals, at the\n"
"high ends, then the roots, in the order of the vectorised search.  family as Py_ssize_t, pole and offset float64,\n"
"loop flags bool, arcs (M, 12) float64.");

static PyObject *family_candidates(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *stacked, *rows, *exists, *pts_obj, *target_obj, *r_min_obj, *ftol_obj, *fractions_obj;
    Constants c;
    Families fam;
    if (!PyArg_ParseTuple(args, "OOOOOOOO" CONSTANTS_FORMAT, &stacked, &rows, &exists, &pts_obj, &target_obj,
                          &r_min_obj, &ftol_obj, &fractions_obj, CONSTANTS_ARGS(c)))
        return NULL;
    c.top = c.two_pi - c.angle_snap;
    Held h = {.held = 0};
    PyObject *result = NULL;
    Bytes ends[2] = {{NULL, 0, 0}, {NULL, 0, 0}}, roots = {NULL, 0, 0};
    Interval *iv = NULL;
    double *at = NULL;
    Py_ssize_t n, parts_inner, total;
    const double *target = buffer_of(&h, target_obj, "d", -1, 0, 0, "target", &n);
    const double *r_min, *ftol, *fractions, *pts;
    if (target == NULL
        || !(r_min = buffer_of(&h, r_min_obj, "d", n, 0, 0, "r_min", NULL))
        || !(ftol = buffer_of(&h, ftol_obj, "d", n, 0, 0, "ftol", NULL))
        || !(fractions = buffer_of(&h, fractions_obj, "d", -1, 0, 0, "fractions", &parts_inner))
        || !(pts = buffer_of(&h, pts_obj, "d", -1, 0, 0, "pts", &total)))
        goto done;
    fam.count = n;
    if (families_of(&h, stacked, rows, exists, &fam) < 0)
        goto done;
    if (parts_inner > 64) {
        PyErr_SetString(PyExc_ValueError, "fractions: at most 64 subdivisions");
        goto done;
    }
    if (n ? total % n != 0 || total / n < 2 : total != 0) {
        PyErr_SetString(PyExc_ValueError, "pts: expected (F, P) cut points, P >= 2");
        goto done;
    }
    const Py_ssize_t p = n ? total / n : 0, m = p > 0 ? p - 1 : 0;
    iv = PyMem_RawMalloc((size_t)(m ? m : 1) * sizeof(Interval));
    at = PyMem_RawMalloc((size_t)(p ? 3 * p : 1) * sizeof(double)); /* length, phi1, phi3 at the cut points */
    if (iv == NULL || at == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    int failed = 0;
    const double limit = 1.0 + c.curvature_limit_slack, loop_top = c.two_pi - c.loop_margin;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t f = 0; f < n && !failed; f++) {
        const double *k = pts + f * p;
        const double *const *g = fam.field;
        const double tgt = target[f], tol = ftol[f], rtol = c.root_tol_fraction * tol;
        double lane[N_ARCS];
        for (Py_ssize_t j = 0; j < p; j++) { /* member_lengths at the cut points */
            double ck, sk;
            cos_sin(k[j], 0.0, 0, &c, &ck, &sk);
            member_arcs(&fam, f, ck, sk, 0, 0, &c, lane);
            at[3 * j] = lane[LENGTH];
            at[3 * j + 1] = lane[PHI1];
            at[3 * j + 2] = lane[PHI3];
        }
        for (Py_ssize_t j = 0; j < m; j++) {
            Interval *v = &iv[j];
            const double lo = k[j], hi = k[j + 1], mid = 0.5 * (lo + hi);
            /* ok: a piece, and |r2| >= r_min at its middle (ccc.middle_curvature) */
            const double ck = cos(mid);
            const double den1 = g[C_BAR][f] + g[A_BAR][f] * ck;
            const double curvature = fam.exists[f] ? fabs(ck / (g[R1][f] * ck + g[PSI][f] * den1)) : INFINITY;
            v->ok = (hi - lo > 0) && (curvature * r_min[f] <= limit);
            /* ccc.nearest_pole: the first of the nearest */
            int best = 0;
            for (int q = 1; q < 3; q++)
                if (fabs(mid - c.poles[q]) < fabs(mid - c.poles[best]))
                    best = q;
            v->pole = c.poles[best];
            v->off_lo = lo - v->pole;
            v->off_hi = hi - v->pole;
            /* search._loop_flags: only where an end angle is near 0 or 2 pi */
            v->loop1 = v->loop3 = 0;
            int near = 0;
            for (int e = 0; e < 2 && !near; e++)
                for (int a = 1; a <= 2; a++) {
                    const double phi = at[3 * (j + e) + a];
                    near |= phi < c.loop_margin || phi > loop_top;
                }
            if (near) {
                member_arcs(&fam, f, cos(mid), sin(mid), 0, 0, &c, lane); /* ccc.loop_flags: no snapping at the pole */
                v->loop1 = lane[PHI1] > M_PI;
                v->loop3 = lane[PHI3] > M_PI;
            }
            /* search._end_lengths less the target */
            for (int e = 0; e < 2; e++) {
                const double *end = &at[3 * (j + e)];
                const double extra1 = (v->loop1 && end[1] == 0.0) ? c.two_pi * g[ABS_R1][f] : 0.0;
                const double extra3 = (v->loop3 && end[2] == 0.0) ? c.two_pi * g[ABS_R3][f] : 0.0;
                const double value = end[0] + extra1 + extra3 - tgt;
                if (e)
                    v->f_hi = value;
                else
                    v->f_lo = value;
            }
        }
        /* exact matches at the ends (every low end, then every high end, of every family: buffered apart) */
        for (int e = 0; e < 2 && !failed; e++)
            for (Py_ssize_t j = 0; j < m && !failed; j++) {
                const Interval *v = &iv[j];
                if (!(v->ok && fabs(e ? v->f_hi : v->f_lo) <= tol))
                    continue;
                Candidate cand = {f, v->pole, e ? v->off_hi : v->off_lo, v->loop1, v->loop3, {0}};
                arcs_near(&fam, f, cand.pole, cand.offset, cand.loop1, cand.loop3, &c, cand.arcs);
                failed = append_bytes(&ends[e], &cand, sizeof cand);
            }
        /* brackets: the straight limit approached where l is infinite there, subdivided, root-found */
        for (Py_ssize_t j = 0; j < m && !failed; j++) {
            Interval *v = &iv[j];
            if (!v->ok)
                continue;
            double off_lo = v->off_lo, off_hi = v->off_hi, f_lo = v->f_lo, f_hi = v->f_hi;
            const int pole_hi = isinf(f_hi) && isfinite(f_lo) && f_lo < 0;
            const int pole_lo = isinf(f_lo) && isfinite(f_hi) && f_hi < 0;
            if (pole_hi || pole_lo) { /* search._approach_pole */
                const double width = off_hi - off_lo;
                double found_off = NAN, found_f = NAN;
                for (int exponent = 1; exponent < 40; exponent++) {
                    const double d = width * pow(10.0, (double)-exponent);
                    const double off = pole_hi ? off_hi - d : off_lo + d;
                    arcs_near(&fam, f, v->pole, off, v->loop1, v->loop3, &c, lane);
                    const double value = lane[LENGTH] - tgt;
                    if (isfinite(value) && value > 0) {
                        found_off = off;
                        found_f = value;
                        break;
                    }
                }
                if (pole_hi) {
                    off_hi = found_off;
                    f_hi = found_f;
                } else {
                    off_lo = found_off;
                    f_lo = found_f;
                }
            }
            if (!(finite_opposite(f_lo, f_hi) && fabs(f_lo) > rtol && fabs(f_hi) > rtol))
                continue;
            /* search._subdivide: the sub-brackets with a sign change, in order */
            double offs[66], fs[66];
            const Py_ssize_t parts = parts_inner + 1;
            offs[0] = off_lo;
            fs[0] = f_lo;
            for (Py_ssize_t q = 0; q < parts_inner; q++) {
                offs[q + 1] = off_lo + (off_hi - off_lo) * fractions[q];
                arcs_near(&fam, f, v->pole, offs[q + 1], v->loop1, v->loop3, &c, lane);
                fs[q + 1] = lane[LENGTH] - tgt;
            }
            offs[parts] = off_hi;
            fs[parts] = f_hi;
            for (Py_ssize_t q = 0; q < parts && !failed; q++) {
                if (!finite_opposite(fs[q], fs[q + 1]))
                    continue;
                Candidate cand = {f, v->pole, 0.0, v->loop1, v->loop3, {0}};
                regula_falsi_lane(&fam, f, v->pole, offs[q], offs[q + 1], fs[q], fs[q + 1], v->loop1, v->loop3, tgt,
                                  tol, &c, &cand.offset, cand.arcs);
                failed = append_bytes(&roots, &cand, sizeof cand);
            }
        }
    }
    Py_END_ALLOW_THREADS
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    /* the columns, ends then roots */
    const Py_ssize_t count = (ends[0].size + ends[1].size + roots.size) / (Py_ssize_t)sizeof(Candidate);
    PyObject *columns[6] = {
        PyBytes_FromStringAndSize(NULL, count * (Py_ssize_t)sizeof(Py_ssize_t)),
        PyBytes_FromStringAndSize(NULL, count * (Py_ssize_t)sizeof(double)),
        PyBytes_FromStringAndSize(NULL, count * (Py_ssize_t)sizeof(double)),
        PyBytes_FromStringAndSize(NULL, count),
        PyBytes_FromStringAndSize(NULL, count),
        PyBytes_FromStringAndSize(NULL, count * N_ARCS * (Py_ssize_t)sizeof(double)),
    };
    int ok = 1;
    for (int q = 0; q < 6; q++)
        ok &= columns[q] != NULL;
    if (ok) {
        Py_ssize_t *family = (Py_ssize_t *)PyBytes_AS_STRING(columns[0]);
        double *pole = (double *)PyBytes_AS_STRING(columns[1]), *offset = (double *)PyBytes_AS_STRING(columns[2]);
        unsigned char *loop1 = (unsigned char *)PyBytes_AS_STRING(columns[3]);
        unsigned char *loop3 = (unsigned char *)PyBytes_AS_STRING(columns[4]);
        double *arcs_out = (double *)PyBytes_AS_STRING(columns[5]);
        const Bytes *parts[3] = {&ends[0], &ends[1], &roots};
        Py_ssize_t i = 0;
        for (int q = 0; q < 3; q++)
            for (Py_ssize_t b = 0; b < parts[q]->size; b += (Py_ssize_t)sizeof(Candidate), i++) {
                const Candidate *cand = (const Candidate *)(parts[q]->data + b);
                family[i] = cand->family;
                pole[i] = cand->pole;
                offset[i] = cand->offset;
                loop1[i] = cand->loop1;
                loop3[i] = cand->loop3;
                memcpy(arcs_out + i * N_ARCS, cand->arcs, sizeof cand->arcs);
            }
        result = PyTuple_New(6);
    }
    for (int q = 0; q < 6; q++) {
        if (result)
            PyTuple_SET_ITEM(result, q, columns[q]);
        else
            Py_XDECREF(columns[q]);
    }
done:
    PyMem_RawFree(ends[0].data);
    PyMem_RawFree(ends[1].data);
    PyMem_RawFree(roots.data);
    PyMem_RawFree(iv);
    PyMem_RawFree(at);
    release_all(&h);
    return result;
}

/* ---- the separation's pair search ---------------------------------------------------------------------- */

/* sort the indices ``order`` (n) by ``key[order[.]]``, ``tmp`` (n) scratch: a bottom-up merge sort (stable) */
static void merge_sort(Py_ssize_t *order, Py_ssize_t *tmp, Py_ssize_t n, const double *key)
{
    for (Py_ssize_t width = 1; width < n; width *= 2) {
        for (Py_ssize_t lo = 0; lo < n; lo += 2 * width) {
            const Py_ssize_t mid = lo + width < n ? lo + width : n, hi = lo + 2 * width < n ? lo + 2 * width : n;
            Py_ssize_t a = lo, b = mid, k = lo;
            while (a < mid && b < hi)
                tmp[k++] = key[order[b]] < key[order[a]] ? order[b++] : order[a++];
            while (a < mid)
                tmp[k++] = order[a++];
            while (b < hi)
                tmp[k++] = order[b++];
        }
        memcpy(order, tmp, (size_t)n * sizeof(Py_ssize_t));
    }
}

/* sort ``order`` by ``key`` where it is nearly sorted already (the span before): insertion sort, or the merge sort
 * once the insertions have moved more than 8 n items */
static void resort(Py_ssize_t *order, Py_ssize_t *tmp, Py_ssize_t n, const double *key)
{
    Py_ssize_t moves = 0;
    for (Py_ssize_t a = 1; a < n; a++) {
        const Py_ssize_t item = order[a];
        const double value = key[item];
        Py_ssize_t b = a - 1;
        while (b >= 0 && key[order[b]] > value) {
            order[b + 1] = order[b];
            b--;
        }
        order[b + 1] = item;
        moves += a - 1 - b;
        if (moves > 8 * n) {
            merge_sort(order, tmp, n, key);
            return;
        }
    }
}

PyDoc_STRVAR(pairs_doc,
"pairs_within_reach(x, y, spans, speeds, tau, extra, widen) -> (span, i, j) as bytes of Py_ssize_t\n\n"
"Every (span g, i < j) whose points (x[g, i], y[g, i]) and (x[g, j], y[g, j]) ((spans, N) float64, metres)\n"
"are within ((speeds[i] + speeds[j]) * tau[g] + extra) * widen (at least 1e-140; m; speeds (N,) m/s, tau\n"
"(spans,) s), finite points: per span a\n"
"sweep over the points sorted by x (from the order of the span before, nearly sorted).");

static PyObject *pairs_within_reach(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *x_obj, *y_obj, *speeds_obj, *tau_obj;
    Py_ssize_t spans, n;
    double extra, widen;
    if (!PyArg_ParseTuple(args, "OOnOOdd", &x_obj, &y_obj, &spans, &speeds_obj, &tau_obj, &extra, &widen))
        return NULL;
    Held h = {.held = 0};
    PyObject *result = NULL;
    Bytes out[3] = {{NULL, 0, 0}, {NULL, 0, 0}, {NULL, 0, 0}}; /* span, i, j as Py_ssize_t */
    Py_ssize_t *order = NULL;
    const double *speeds = buffer_of(&h, speeds_obj, "d", -1, 0, 0, "speeds", &n);
    const double *x, *y, *tau;
    if (speeds != NULL && n && spans > PY_SSIZE_T_MAX / n) {
        PyErr_SetString(PyExc_OverflowError, "pairs_within_reach: spans * N points is too many");
        goto done;
    }
    if (speeds == NULL || spans < 0
        || !(x = buffer_of(&h, x_obj, "d", spans * n, 0, 0, "x", NULL))
        || !(y = buffer_of(&h, y_obj, "d", spans * n, 0, 0, "y", NULL))
        || !(tau = buffer_of(&h, tau_obj, "d", spans, 0, 0, "tau", NULL))) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "spans must be >= 0");
        goto done;
    }
    order = PyMem_RawMalloc((size_t)(n ? 2 * n : 1) * sizeof(Py_ssize_t)); /* and the sort's scratch */
    if (order == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double fastest = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        order[i] = i;
        fastest = speeds[i] > fastest ? speeds[i] : fastest;
    }
    int failed = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t g = 0; g < spans && !failed; g++) {
        const double *gx = x + g * n, *gy = y + g * n;
        if (g == 0)
            merge_sort(order, order + n, n, gx);
        else
            resort(order, order + n, n, gx); /* the points moved little since the span before */
        const double t = tau[g];
        for (Py_ssize_t a = 0; a < n && !failed; a++) {
            const Py_ssize_t i = order[a];
            const double xi = gx[i], yi = gy[i], vi = speeds[i];
            const double window = ((vi + fastest) * t + extra) * widen;
            for (Py_ssize_t b = a + 1; b < n; b++) {
                const Py_ssize_t j = order[b];
                const double dx = gx[j] - xi;
                if (dx > window)
                    break;
                /* (at least 1e-140 m: no squared distance below it is lost to underflow) */
                const double limit = fmax(((vi + speeds[j]) * t + extra) * widen, 1e-140);
                const double dy = gy[j] - yi;
                if (dx * dx + dy * dy <= limit * limit) {
                    const Py_ssize_t pair[3] = {g, i < j ? i : j, i < j ? j : i};
                    for (int k = 0; k < 3 && !failed; k++)
                        failed = append_bytes(&out[k], &pair[k], sizeof pair[k]);
                }
            }
        }
    }
    Py_END_ALLOW_THREADS
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    result = PyTuple_New(3);
    for (int k = 0; result && k < 3; k++) {
        PyObject *bytes = PyBytes_FromStringAndSize(out[k].data, out[k].size);
        if (bytes == NULL) {
            Py_CLEAR(result);
            break;
        }
        PyTuple_SET_ITEM(result, k, bytes);
    }
done:
    for (int k = 0; k < 3; k++)
        PyMem_RawFree(out[k].data);
    PyMem_RawFree(order);
    release_all(&h);
    return result;
}

static PyMethodDef methods[] = {
    {"arcs", arcs, METH_VARARGS, arcs_doc},
    {"family_candidates", family_candidates, METH_VARARGS, family_candidates_doc},
    {"pairs_within_reach", pairs_within_reach, METH_VARARGS, pairs_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "kernels",
    "The native twins of the search and separation loops of ccc_planner (kernels.c).", -1, methods,
    NULL, NULL, NULL, NULL,
};

/* the interface version: ccc_planner/native/__init__.py loads only a build of the same API */
#define KERNELS_API 1

PyMODINIT_FUNC PyInit_kernels(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && PyModule_AddIntConstant(m, "API", KERNELS_API) < 0)
        Py_CLEAR(m);
    return m;
}

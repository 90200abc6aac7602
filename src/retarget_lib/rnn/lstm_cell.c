/* One time step of many stacked LSTM layers, forwards and backwards, in one pass.
 *
 * retarget_lib.rnn.kernel compiles this file at first use and calls it through
 * ctypes; retarget_lib.rnn.batched uses it for float32 tensors on the CPU. The
 * matrix products stay in torch: this file does only the per-element gate
 * arithmetic, which torch runs as about ten separate passes per step forwards
 * and twenty backwards, each reading and writing whole tensors.
 *
 * Shapes: M models, B examples, H hidden units; gates in TensorFlow's order
 * i, j, f, o, so a row of gates holds 4H values. A tensor "with model stride"
 * is (M, B, K) with its rows (b) K apart and its models `*_ms` apart; the
 * others are contiguous (M, B, K).
 *
 * The formulas are batched.py's: c = c_prev sigmoid(f) + sigmoid(i) tanh(j),
 * h = tanh(c) sigmoid(o), the forget bias being already in the inputs.
 */
#include <math.h>
#include <string.h>

/* e^x - 1 for float32, to about 2e-7 relative, with no library call, so that
 * the loops below vectorise with any C compiler. x = n ln 2 + r with n an
 * integer and |r| <= ln(2) / 2 (ln 2 in two parts, so that r is exact);
 * e^r - 1 = r (1 + r/2! + ... + r^6/7!), whose first neglected term is
 * below 6e-9; then e^x - 1 = 2^n (e^r - 1) + (2^n - 1), 2^n built from its
 * exponent bits. Working with e^x - 1 rather than e^x keeps tanh accurate
 * near 0. Arguments are clamped to +-87, where float32's e^x ends. */
static inline float exp_minus_1(float x) {
    x = x < -87.0f ? -87.0f : (x > 87.0f ? 87.0f : x);
    float n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f; /* round(x / ln 2) */
    float r = fmaf(n, -0.693145751953125f, x);
    r = fmaf(n, -1.4286068203094172e-06f, r);
    float p = 1.0f / 5040.0f;
    p = fmaf(p, r, 1.0f / 720.0f);
    p = fmaf(p, r, 1.0f / 120.0f);
    p = fmaf(p, r, 1.0f / 24.0f);
    p = fmaf(p, r, 1.0f / 6.0f);
    p = fmaf(p, r, 0.5f);
    p = fmaf(p, r, 1.0f);
    int bits = ((int)n + 127) << 23;
    float scale;
    memcpy(&scale, &bits, sizeof scale);
    return fmaf(scale, r * p, scale - 1.0f);
}

static inline float sigmoid(float x) { return 1.0f / (2.0f + exp_minus_1(-x)); }

static inline float tanh_(float x) {
    float e = exp_minus_1(2.0f * x);
    return e / (e + 2.0f);
}

/* The loops below take their optional arguments as compile-time flags, and
 * each combination is a function of its own (FORWARD_VARIANT, BACKWARD_VARIANT),
 * so that every variant
 * is a loop without branches that compilers vectorise on any SIMD width: a
 * branch on a NULL pointer inside the loop stops gcc from vectorising it for
 * AVX2, and inlined into the threaded loops below, some variants were left
 * scalar (OpenMP outlines those loops before constants propagate). */
#define INLINE static inline __attribute__((always_inline))

INLINE void forward_row(const float *p, const float *q, float *a, const float *cp, float *c,
                        float *tc, float *hr, long H, const int has_q, const int has_cp,
                        const int has_tc) {
#pragma omp simd
    for (long k = 0; k < H; k++) {
        float gi = p[k], gj = p[H + k], gf = p[2 * H + k], go = p[3 * H + k];
        if (has_q) {
            gi += q[k];
            gj += q[H + k];
            gf += q[2 * H + k];
            go += q[3 * H + k];
        }
        float i = sigmoid(gi), j = tanh_(gj), f = sigmoid(gf), o = sigmoid(go);
        float cv = i * j + (has_cp ? f * cp[k] : 0.0f);
        float t = tanh_(cv);
        a[k] = i;
        a[H + k] = j;
        a[2 * H + k] = f;
        a[3 * H + k] = o;
        c[k] = cv;
        if (has_tc) tc[k] = t;
        hr[k] = t * o;
    }
}

#define NOINLINE static __attribute__((noinline))
#define FORWARD_VARIANT(NAME, Q, CP, TC)                                                    \
    NOINLINE void NAME(const float *p, const float *q, float *a, const float *cp, float *c, \
                       float *tc, float *hr, long H) {                                       \
        forward_row(p, q, a, cp, c, tc, hr, H, Q, CP, TC);                                   \
    }
FORWARD_VARIANT(forward_000, 0, 0, 0)
FORWARD_VARIANT(forward_001, 0, 0, 1)
FORWARD_VARIANT(forward_010, 0, 1, 0)
FORWARD_VARIANT(forward_011, 0, 1, 1)
FORWARD_VARIANT(forward_100, 1, 0, 0)
FORWARD_VARIANT(forward_101, 1, 0, 1)
FORWARD_VARIANT(forward_110, 1, 1, 0)
FORWARD_VARIANT(forward_111, 1, 1, 1)

typedef void (*forward_fn)(const float *, const float *, float *, const float *, float *,
                           float *, float *, long);
static const forward_fn FORWARD[8] = {forward_000, forward_001, forward_010, forward_011,
                                      forward_100, forward_101, forward_110, forward_111};

/* pre: the input product of step t (model stride); rec: h_{t-1} W_h, contiguous,
 * or NULL at the first step. Writes the activated gates to acts (model stride;
 * may be pre itself), the cell state to c (may be c_prev), tanh(c) to tc
 * unless NULL, and h to h (model stride). */
void lstm_forward_step(const float *pre, long pre_ms, const float *rec, float *acts, long acts_ms,
                       const float *c_prev, float *c, float *tc, float *h, long h_ms, long M,
                       long B, long H) {
    const int flags = (rec != 0) << 2 | (c_prev != 0) << 1 | (tc != 0);
#pragma omp parallel for collapse(2) if (M * B * H > 16384)
    for (long m = 0; m < M; m++) {
        for (long b = 0; b < B; b++) {
            long r = (m * B + b) * H;
            const float *p = pre + m * pre_ms + b * 4 * H, *q = rec ? rec + r * 4 : 0;
            const float *cp = c_prev ? c_prev + r : 0;
            float *a = acts + m * acts_ms + b * 4 * H, *t = tc ? tc + r : 0;
            float *hr = h + m * h_ms + b * H;
            FORWARD[flags](p, q, a, cp, c + r, t, hr, H);
        }
    }
}

INLINE void backward_row(const float *a, const float *cp, const float *tc, const float *g,
                         const float *dh, float *dc, float *d, long H, const int has_cp,
                         const int has_dh, const int dc_set) {
#pragma omp simd
    for (long k = 0; k < H; k++) {
        float i = a[k], j = a[H + k], f = a[2 * H + k], o = a[3 * H + k];
        float t = tc[k];
        float grad_h = g[k] + (has_dh ? dh[k] : 0.0f);
        float u = grad_h * o;                       /* reaches tanh(c) */
        float v = u * t;                            /* reaches o */
        float grad_c = (dc_set ? dc[k] : 0.0f) + u - v * t;
        d[k] = grad_c * j * i * (1.0f - i);
        d[H + k] = grad_c * i * (1.0f - j * j);
        d[2 * H + k] = has_cp ? grad_c * cp[k] * f * (1.0f - f) : 0.0f;
        d[3 * H + k] = v * (1.0f - o);
        dc[k] = grad_c * f;
    }
}

#define BACKWARD_VARIANT(NAME, CP, DH, DC)                                                   \
    NOINLINE void NAME(const float *a, const float *cp, const float *tc, const float *g,     \
                       const float *dh, float *dc, float *d, long H) {                        \
        backward_row(a, cp, tc, g, dh, dc, d, H, CP, DH, DC);                                 \
    }
BACKWARD_VARIANT(backward_000, 0, 0, 0)
BACKWARD_VARIANT(backward_001, 0, 0, 1)
BACKWARD_VARIANT(backward_010, 0, 1, 0)
BACKWARD_VARIANT(backward_011, 0, 1, 1)
BACKWARD_VARIANT(backward_100, 1, 0, 0)
BACKWARD_VARIANT(backward_101, 1, 0, 1)
BACKWARD_VARIANT(backward_110, 1, 1, 0)
BACKWARD_VARIANT(backward_111, 1, 1, 1)

typedef void (*backward_fn)(const float *, const float *, const float *, const float *,
                            const float *, float *, float *, long);
static const backward_fn BACKWARD[8] = {backward_000, backward_001, backward_010, backward_011,
                                        backward_100, backward_101, backward_110, backward_111};

/* The gradient of step t's gate pre-activations, dg (model stride), from the
 * gradient reaching its h: gh (model stride) plus dh (contiguous; NULL for
 * none). dc carries the gradient of the cell state from step t + 1 (read only
 * if dc_set) and leaves with that of c_{t-1}. acts and tc are what the forward
 * step wrote; c_prev is NULL at the first step. */
void lstm_backward_step(const float *acts, const float *c_prev, const float *tc, const float *gh,
                        long gh_ms, const float *dh, float *dc, int dc_set, float *dg, long dg_ms,
                        long M, long B, long H) {
    const int flags = (c_prev != 0) << 2 | (dh != 0) << 1 | (dc_set != 0);
#pragma omp parallel for collapse(2) if (M * B * H > 16384)
    for (long m = 0; m < M; m++) {
        for (long b = 0; b < B; b++) {
            long r = (m * B + b) * H;
            const float *a = acts + r * 4, *cp = c_prev ? c_prev + r : 0;
            const float *g = gh + m * gh_ms + b * H, *dhr = dh ? dh + r : 0;
            float *d = dg + m * dg_ms + b * 4 * H;
            BACKWARD[flags](a, cp, tc + r, g, dhr, dc + r, d, H);
        }
    }
}

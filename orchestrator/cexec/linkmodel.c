/* linkmodel.c: see linkmodel.h; the twin of orchestrator/linkmodel.py (same draws, same
 * operations in the same order). Build: cc -std=c99 -O2 -ffp-contract=off -c linkmodel.c */
#include "linkmodel.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LM_TWO_PI 6.283185307179586
/* PCG's default 128-bit multiplier, 2549297995355413924 * 2**64 + 4865540595714422341 */
#define LM_MUL_HI 2549297995355413924ULL
#define LM_MUL_LO 4865540595714422341ULL

void lm_pcg64_set(lm_pcg64 *g, uint64_t s_hi, uint64_t s_lo, uint64_t i_hi, uint64_t i_lo)
{
    g->s_hi = s_hi;
    g->s_lo = s_lo;
    g->i_hi = i_hi;
    g->i_lo = i_lo;
}

/* the high 64 bits of a 64 x 64 product */
static uint64_t mulhi64(uint64_t a, uint64_t b)
{
    uint64_t a0 = a & 0xffffffffULL, a1 = a >> 32, b0 = b & 0xffffffffULL, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffULL) + (p10 & 0xffffffffULL);
    return p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

/* (hi, lo) = (hi, lo) * MUL + (ihi, ilo) mod 2**128 */
static void lcg128(uint64_t *hi, uint64_t *lo, uint64_t ihi, uint64_t ilo)
{
    uint64_t l = *lo * LM_MUL_LO;
    uint64_t h = mulhi64(*lo, LM_MUL_LO) + *hi * LM_MUL_LO + *lo * LM_MUL_HI;
    uint64_t nl = l + ilo;
    h += ihi + (nl < l);
    *lo = nl;
    *hi = h;
}

uint64_t lm_pcg64_next(lm_pcg64 *g)
{
    /* state = state * MUL + inc (mod 2**128), then the XSL-RR output of the new state */
    lcg128(&g->s_hi, &g->s_lo, g->i_hi, g->i_lo);
    {
        uint64_t x = g->s_hi ^ g->s_lo;
        unsigned r = (unsigned)(g->s_hi >> 58);
        return (x >> r) | (x << ((64u - r) & 63u));
    }
}

/* numpy's SeedSequence(entropy = [seed, index]).generate_state(4, uint64): the pool of 4 words
 * mixed from the entropy, then 8 32-bit words drawn from it (hashmix constants of numpy's
 * bit_generator.pyx) */
static uint32_t hashmix(uint32_t v, uint32_t *hc)
{
    v ^= *hc;
    *hc *= 0x931e8875u;
    v *= *hc;
    v ^= v >> 16;
    return v;
}

static uint32_t mix(uint32_t x, uint32_t y)
{
    uint32_t r = 0xca01f9ddu * x - 0x4973f715u * y;
    r ^= r >> 16;
    return r;
}

void lm_pcg64_seed(lm_pcg64 *g, uint32_t seed, uint32_t index)
{
    uint32_t pool[4], words[8], hc = 0x43b0d7e5u, hb = 0x8b51f9ddu;
    uint64_t v[4], st_hi = 0, st_lo = 0, inc_hi, inc_lo;
    int i, j;
    pool[0] = hashmix(seed, &hc);
    pool[1] = hashmix(index, &hc);
    pool[2] = hashmix(0, &hc);
    pool[3] = hashmix(0, &hc);
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++)
            if (i != j)
                pool[j] = mix(pool[j], hashmix(pool[i], &hc));
    for (i = 0; i < 8; i++) {
        uint32_t d = pool[i % 4];
        d ^= hb;
        hb *= 0x58f38dedu;
        d *= hb;
        d ^= d >> 16;
        words[i] = d;
    }
    for (i = 0; i < 4; i++)
        v[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
    /* pcg64_set_seed(state = v[0]:v[1], seq = v[2]:v[3]): inc = seq << 1 | 1; step; += state; step */
    inc_hi = (v[2] << 1) | (v[3] >> 63);
    inc_lo = (v[3] << 1) | 1u;
    lcg128(&st_hi, &st_lo, inc_hi, inc_lo);
    st_lo += v[1];
    st_hi += v[0] + (st_lo < v[1]);
    lcg128(&st_hi, &st_lo, inc_hi, inc_lo);
    lm_pcg64_set(g, st_hi, st_lo, inc_hi, inc_lo);
}

double lm_pcg64_double(lm_pcg64 *g)
{
    return (double)(lm_pcg64_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

void lm_link_resume(lm_link *L, const lm_params *p, const lm_pcg64 *g_now, int64_t tpos, int64_t spike_left,
                    int bad, double last)
{
    memset(L, 0, sizeof *L);
    L->p = *p;
    L->g = *g_now;
    L->log1mp = p->spike_len > 1.0 ? log(1.0 - 1.0 / p->spike_len) : 0.0;
    L->tpos = tpos;
    L->spike_left = spike_left;
    L->bad = bad;
    L->last = last;
}

int lm_link_init(lm_link *L, const lm_params *p, const lm_pcg64 *g0)
{
    lm_link_resume(L, p, g0, 0, 0, 0, -INFINITY);
    if (p->random && p->dist == LM_DIST_TRACE) {
        if (p->trace == NULL || p->trace_n <= 0)
            return -1;
        L->tpos = (int64_t)floor(lm_pcg64_double(&L->g) * (double)p->trace_n);
    }
    return 0;
}

int lm_link_send(lm_link *L, int64_t tick, double *arrival)
{
    const lm_params *p = &L->p;
    lm_pcg64 *g = &L->g;
    double a = (double)(tick + p->delay_ticks);
    double extra = 0.0;
    if (!p->random && p->jitter_ticks == 0.0) {
        *arrival = a;    /* a fixed delay: never reordered, nothing drawn */
        return 1;
    }
    if (p->jitter_ticks != 0.0)
        a = a + lm_pcg64_double(g) * p->jitter_ticks;
    if (p->dist == LM_DIST_TRACE) {
        extra = p->trace[L->tpos];
        L->tpos += 1;
        if (L->tpos == p->trace_n)
            L->tpos = 0;
    } else if (p->dist == LM_DIST_NORMAL || p->dist == LM_DIST_LOGNORMAL) {
        double u1 = lm_pcg64_double(g);
        double u2 = lm_pcg64_double(g);
        double z = sqrt(-2.0 * log(1.0 - u1)) * cos(LM_TWO_PI * u2);
        if (p->dist == LM_DIST_NORMAL) {
            extra = p->delay_mean + p->delay_std * z;
            if (extra < 0.0)
                extra = 0.0;
        } else {
            extra = p->delay_median * exp(p->delay_sigma * z);
        }
    }
    if (p->spike_p > 0.0) {
        if (L->spike_left == 0 && lm_pcg64_double(g) < p->spike_p) {
            double u2 = lm_pcg64_double(g);
            L->spike_left = L->log1mp == 0.0 ? 1 : 1 + (int64_t)floor(log(1.0 - u2) / L->log1mp);
        }
        if (L->spike_left > 0) {
            extra = extra + p->spike_delay;
            L->spike_left -= 1;
        }
    }
    if (p->dist != LM_DIST_NONE || p->spike_p > 0.0)
        a = a + extra * p->ticks_per_second;
    if (p->loss_model == LM_LOSS_GE) {
        int lost = lm_pcg64_double(g) < (L->bad ? p->loss_bad : p->loss_good);
        if (L->bad) {
            if (lm_pcg64_double(g) < p->p_bg)
                L->bad = 0;
        } else if (lm_pcg64_double(g) < p->p_gb) {
            L->bad = 1;
        }
        if (lost)
            return 0;
    } else if (p->loss > 0.0 && lm_pcg64_double(g) < p->loss) {
        return 0;
    }
    if (p->order == LM_ORDER_FIFO) {
        if (a < L->last)
            a = L->last;
        L->last = a;
    }
    *arrival = a;
    return 1;
}

int lm_queue_init(lm_queue *q, int nv, int64_t cap)
{
    memset(q, 0, sizeof *q);
    q->nv = nv;
    if (cap < 4)
        cap = 4;
    q->arr = (double *)malloc((size_t)cap * sizeof(double));
    q->sent = (int64_t *)malloc((size_t)cap * sizeof(int64_t));
    q->vals = (double *)malloc((size_t)cap * (size_t)(nv > 0 ? nv : 1) * sizeof(double));
    if (!q->arr || !q->sent || !q->vals) {
        lm_queue_free(q);
        return -1;
    }
    q->cap = cap;
    return 0;
}

static void set_storage(lm_queue *q, int64_t cap, double *arr, int64_t *sent, double *vals)
{
    q->cap = cap;
    q->arr = arr;
    q->sent = sent;
    q->vals = vals;
}

void lm_queue_free(lm_queue *q)
{
    if (!q->fixed) {
        free(q->arr);
        free(q->sent);
        free(q->vals);
    }
    set_storage(q, 0, NULL, NULL, NULL);
    q->len = q->head = 0;
}

int lm_queue_attach(lm_queue *q, int nv, int64_t cap, double *arr, int64_t *sent, double *vals)
{
    if (cap < 1 || !arr || !sent || !vals)
        return -1;
    q->nv = nv;
    q->fixed = 1;
    set_storage(q, cap, arr, sent, vals);   /* head and len kept */
    return 0;
}

static int grow(lm_queue *q)
{
    int64_t cap = q->cap * 2, i;
    size_t nv = (size_t)(q->nv > 0 ? q->nv : 1);
    double *arr, *vals;
    int64_t *sent;
    if (q->fixed)
        return -1;
    arr = (double *)malloc((size_t)cap * sizeof(double));
    sent = (int64_t *)malloc((size_t)cap * sizeof(int64_t));
    vals = (double *)malloc((size_t)cap * nv * sizeof(double));
    if (!arr || !sent || !vals) {
        free(arr);
        free(sent);
        free(vals);
        return -1;
    }
    for (i = 0; i < q->len; i++) {
        int64_t k = (q->head + i) % q->cap;
        arr[i] = q->arr[k];
        sent[i] = q->sent[k];
        memcpy(vals + (size_t)i * nv, q->vals + (size_t)k * nv, nv * sizeof(double));
    }
    free(q->arr);
    free(q->sent);
    free(q->vals);
    set_storage(q, cap, arr, sent, vals);
    q->head = 0;
    return 0;
}

static int append(lm_queue *q, double arrival, int64_t sent, const double *v)
{
    int64_t k;
    if (q->len == q->cap && grow(q) != 0)
        return -1;
    k = (q->head + q->len) % q->cap;
    q->arr[k] = arrival;
    q->sent[k] = sent;
    if (q->nv > 0)
        memcpy(q->vals + (size_t)k * (size_t)q->nv, v, (size_t)q->nv * sizeof(double));
    q->len += 1;
    return 0;
}

int lm_queue_first(lm_queue *q, const double *v, int64_t sent)
{
    q->head = 0;
    q->len = 0;
    return append(q, -INFINITY, sent, v);
}

int lm_queue_push(lm_queue *q, int order, double arrival, int64_t sent, const double *v)
{
    if (order == LM_ORDER_LATEST) {
        while (q->len > 1 && q->arr[(q->head + q->len - 1) % q->cap] >= arrival)
            q->len -= 1;
    }
    return append(q, arrival, sent, v);
}

const double *lm_queue_read(lm_queue *q, double tick, int64_t *sent)
{
    while (q->len > 1 && q->arr[(q->head + 1) % q->cap] <= tick) {
        q->head = (q->head + 1) % q->cap;
        q->len -= 1;
    }
    if (sent)
        *sent = q->sent[q->head];
    return q->vals + (size_t)q->head * (size_t)(q->nv > 0 ? q->nv : 1);
}

int lm_link_push(lm_link *L, lm_queue *q, int64_t tick, const double *v)
{
    double a;
    if (!lm_link_send(L, tick, &a))
        return 0;
    return lm_queue_push(q, L->p.order, a, tick, v) == 0 ? 1 : -1;
}

/* linkmodel.h: the connections' link models in C99, the twin of orchestrator/linkmodel.py and
 * links.Ring (no Python, no globals, no allocation but the queue's own buffer).
 *
 * What it does (semantics: orchestrator/README.md, "Link models"): a sample a producer sends
 * at integer tick t arrives at a float tick a = t + delay + drawn parts, or is lost; the
 * consumer at tick T holds the newest value whose arrival is <= T under the ordering rule
 * (latest: a sample overtaken by a newer one is dropped; fifo: a late sample holds back the
 * ones behind it), and keeps the last value it received when samples are lost.
 *
 * How the executor (orchestrator/cexec) uses it, per connection that the planner marks as a
 * history (any delay, jitter, link model, or a history link of the algorithm):
 *
 *   1. the planner hands, per connection: lm_params (from linkmodel.LinkParams, the fixed
 *      delay in ticks, jitter in ticks = jitter_s * ticks_per_second, ticks_per_second, the
 *      trace's delays) and the generator's initial 128-bit state and increment
 *      (linkmodel.initial_state(seed, connection index): numpy's PCG64 seeded [seed, index];
 *      a grouped connection's variables share the raw index, hence the same draws);
 *      (a C executor taking over after the Python loop ran some points: links.Ring.c_state()
 *      and lm_link_resume instead of lm_link_init, its entries pushed into the queue);
 *   2. at setup: lm_pcg64_set, lm_link_init (draws the trace offset), lm_queue_init with the
 *      number of values per sample (1 per expanded connection as the Python loop has them, or
 *      a grouped connection's n variables as one packet: the same deliveries), then
 *      lm_queue_first with the producer's outputs after initialization, sent at start;
 *   3. after each step of the producer whose outputs are valid at tick tv (t, or t + h for
 *      standard / continuous producers): lm_link_push(link, queue, tv, values);
 *   4. before each step of the consumer at tick T: v = lm_queue_read(queue, T, &sent), copy v
 *      into its inputs; an age_to input gets (double)(T - sent) / ticks_per_second.
 *
 * Numbers: every operation is the Python reference's in the same order (see linkmodel.py's
 * docstring for the draws); compile with -std=c99 -ffp-contract=off (no fused multiply-add)
 * and link libm: the C and Python draws and deliveries are then equal bit for bit
 * (tests/orchestrator/test_linkmodel_c.py). Queue values are doubles (Real connections; an integer or
 * Boolean value fits a double exactly).
 */
#ifndef ORCHESTRATOR_LINKMODEL_H
#define ORCHESTRATOR_LINKMODEL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* numpy's PCG64 (XSL-RR 128/64): state and increment as 64-bit halves */
typedef struct {
    uint64_t s_hi, s_lo, i_hi, i_lo;
} lm_pcg64;

void lm_pcg64_set(lm_pcg64 *g, uint64_t s_hi, uint64_t s_lo, uint64_t i_hi, uint64_t i_lo);
uint64_t lm_pcg64_next(lm_pcg64 *g);            /* next_uint64 */
double lm_pcg64_double(lm_pcg64 *g);            /* (next_uint64 >> 11) * 2**-53, in [0, 1) */
/* the state of numpy.random.default_rng([seed, index]) (SeedSequence in C, for a host without
 * Python: the link FMU); the executor may take linkmodel.initial_state's instead */
void lm_pcg64_seed(lm_pcg64 *g, uint32_t seed, uint32_t index);

enum { LM_DIST_NONE = 0, LM_DIST_NORMAL = 1, LM_DIST_LOGNORMAL = 2, LM_DIST_TRACE = 3 };
enum { LM_LOSS_BERNOULLI = 0, LM_LOSS_GE = 1 };
enum { LM_ORDER_LATEST = 0, LM_ORDER_FIFO = 1 };

typedef struct {
    int64_t delay_ticks;      /* the fixed delay, exact ticks */
    double jitter_ticks;      /* uniform [0, jitter) in ticks; 0: none */
    double ticks_per_second;  /* the time base (random delays and spikes are in seconds) */
    int random;               /* 0: no draw at all (arrival = tick + delay_ticks); 1: the model below */
    int loss_model;           /* LM_LOSS_* */
    double loss;              /* Bernoulli probability */
    double p_gb, p_bg, loss_good, loss_bad;   /* Gilbert-Elliott */
    int dist;                 /* LM_DIST_* */
    double delay_mean, delay_std;             /* normal (s), clamped at 0 */
    double delay_median, delay_sigma;         /* lognormal: median (s), sigma of the log */
    const double *trace;      /* LM_DIST_TRACE: delays (s), borrowed: kept alive by the caller */
    int64_t trace_n;
    double spike_p, spike_delay, spike_len;   /* start probability, extra delay (s), mean length */
    int order;                /* LM_ORDER_* */
} lm_params;

typedef struct {
    lm_params p;
    lm_pcg64 g;
    int64_t tpos;             /* next trace index */
    int64_t spike_left;       /* samples left in the current spike */
    double log1mp;            /* log(1 - 1/spike_len), 0 when spike_len <= 1 */
    int bad;                  /* Gilbert-Elliott state: 1 bad */
    double last;              /* fifo: the previous arrival (-inf before the first) */
} lm_link;

/* the link's state from its parameters and the generator's initial state (draws the trace
 * offset when dist is LM_DIST_TRACE); 0, or -1 for bad parameters (trace without delays) */
int lm_link_init(lm_link *L, const lm_params *p, const lm_pcg64 *g0);

/* the same link carried on from a state the Python side hands over mid-run (links.Ring.c_state:
 * the generator's state after the draws used, the model's trace position, spike and
 * Gilbert-Elliott state, the fifo rule's previous arrival); nothing is drawn */
void lm_link_resume(lm_link *L, const lm_params *p, const lm_pcg64 *g_now, int64_t tpos, int64_t spike_left,
                    int bad, double last);

/* one sample sent at tick: 1 and *arrival (fifo clamp applied), or 0: lost (nothing changes
 * but the generator and the model's state) */
int lm_link_send(lm_link *L, int64_t tick, double *arrival);

/* the delivery queue of one connection: entries (arrival, sent tick, nv values), arrivals
 * increasing; the first entry is the value the consumer holds */
typedef struct {
    int nv;
    int64_t cap, head, len;
    double *arr;
    int64_t *sent;
    double *vals;             /* cap * nv */
    int fixed;                /* storage attached by the caller (lm_queue_attach): never grows */
} lm_queue;

int lm_queue_init(lm_queue *q, int nv, int64_t cap);   /* 0, or -1 out of memory */
void lm_queue_free(lm_queue *q);
/* the queue on storage the caller owns (cap entries: arr[cap], sent[cap], vals[cap * nv]),
 * keeping head and len: an FMU whose state is plain memory attaches its arrays before each use,
 * so a copied state stays valid; a push into a full attached queue fails (-1) */
int lm_queue_attach(lm_queue *q, int nv, int64_t cap, double *arr, int64_t *sent, double *vals);
/* the held value before any arrival (the producer's outputs after initialization) */
int lm_queue_first(lm_queue *q, const double *v, int64_t sent);
/* an arrived-or-future entry; LM_ORDER_LATEST drops queued entries arriving at or after it
 * (never the held one); 0, or -1 out of memory */
int lm_queue_push(lm_queue *q, int order, double arrival, int64_t sent, const double *v);
/* the values held at tick (entries whose successor arrived <= tick are dropped); *sent (if
 * not NULL) the held sample's send tick */
const double *lm_queue_read(lm_queue *q, double tick, int64_t *sent);

/* lm_link_send, then lm_queue_push when it arrives: 1 queued, 0 lost, -1 out of memory */
int lm_link_push(lm_link *L, lm_queue *q, int64_t tick, const double *v);

#ifdef __cplusplus
}
#endif

#endif

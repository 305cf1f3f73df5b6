/* The fmi backend's generic C step helper (orchestrator/backends/cstep.py compiles and loads it).

   It knows FMI 2.0 only: an op calls an FMU's own fmi2SetReal / fmi2DoStep / fmi2GetReal
   through their function pointers (taken from the FMU's library by the host), checks each
   status and the finiteness of the outputs, and copies values between the hosts' buffers.
   No FMU needs an extension symbol; nothing here knows any model.

   What an op does is what the Python path does, call for call, in the same order with the
   same values (orchestrator/backends/fmi2.py ``_raw_step`` and the input copies of
   orchestrator/loop.py ``read``):

     copies   in_buf[dst[i]] = *src[i]                    (a zero-delay link's values)
     step     fmi2SetReal(c, in_vr, n_in, in_buf)          (when n_in > 0)
              fmi2DoStep(c, tf, h, fmi2True)
              fmi2GetReal(c, out_vr, n_out, out_buf)
              s = 0.0 + out[0] + out[1] + ...; s - s != 0.0 -> non-finite
                                                          (Python's sum() of the list, then the
                                                           loop's test: the same additions;
                                                           flagged, the host's test decides)

   A status > fmi2Warning stops at once (the later calls of that op and the later ops are not
   made); the host then runs its own failure path for that call (messages, fmi2Terminated).  */

#include <stddef.h>

typedef int (*qs_set_t)(void *, const unsigned int *, size_t, const double *);
typedef int (*qs_do_t)(void *, double, double, int);
typedef int (*qs_get_t)(void *, const unsigned int *, size_t, double *);

typedef struct {
    void *c;
    qs_set_t set;
    qs_do_t dostep;
    qs_get_t get;
    const unsigned int *in_vr;
    size_t n_in;
    double *in_buf;
    const unsigned int *out_vr;
    size_t n_out;
    double *out_buf;
    double h;                      /* the communication step size */
    size_t n_copy;                 /* copies into in_buf before the step */
    const size_t *copy_dst;
    double *const *copy_src;
    int do_step;                   /* 0: the copies only (a read of its own) */
    int pad;
} qs_op;

enum { QS_SET = 1, QS_DO = 2, QS_GET = 3, QS_NONFINITE = 4 };

/* Run ops[from .. n) at the instances' time tf.  Returns n when every op ran through, else
   the index of the op that stopped, with res[0] what stopped it (QS_SET, QS_DO, QS_GET:
   that call returned res[1] > fmi2Warning; QS_NONFINITE: the outputs after a step whose
   statuses were all <= fmi2Warning) and res[1] the status (the worst one for QS_NONFINITE). */
int qs_run(qs_op *ops, int from, int n, double tf, int *res)
{
    for (int k = from; k < n; k++) {
        qs_op *o = &ops[k];
        for (size_t i = 0; i < o->n_copy; i++)
            o->in_buf[o->copy_dst[i]] = *o->copy_src[i];
        if (!o->do_step)
            continue;
        int worst = 0, st;
        if (o->n_in) {
            st = o->set(o->c, o->in_vr, o->n_in, o->in_buf);
            if (st > 1) { res[0] = QS_SET; res[1] = st; return k; }
            worst = st;
        }
        st = o->dostep(o->c, tf, o->h, 1);
        if (st > 1) { res[0] = QS_DO; res[1] = st; return k; }
        if (st > worst) worst = st;
        st = o->get(o->c, o->out_vr, o->n_out, o->out_buf);
        if (st > 1) { res[0] = QS_GET; res[1] = st; return k; }
        if (st > worst) worst = st;
        double s = 0.0;
        const double *v = o->out_buf;
        for (size_t i = 0; i < o->n_out; i++)
            s += v[i];
        /* s non-finite: the loop's test fails; |s| > 1e300: it may (a Python whose sum()
           compensates rounding, 3.12 on, can round a finite s near the largest double up to
           inf): the host's own test decides, and the run goes on from op k + 1 if it passes */
        if (s - s != 0.0 || s > 1e300 || s < -1e300) { res[0] = QS_NONFINITE; res[1] = worst; return k; }
    }
    return n;
}

/* One step of one op with its step size h (the reference loop's per-instance step): the
   worst status of its calls, or the failing one (res[0] then says which call; 0 if none). */
int qs_step(qs_op *o, double tf, double h, int *res)
{
    int worst = 0, st;
    res[0] = 0;
    if (o->n_in) {
        st = o->set(o->c, o->in_vr, o->n_in, o->in_buf);
        if (st > 1) { res[0] = QS_SET; return st; }
        worst = st;
    }
    st = o->dostep(o->c, tf, h, 1);
    if (st > 1) { res[0] = QS_DO; return st; }
    if (st > worst) worst = st;
    st = o->get(o->c, o->out_vr, o->n_out, o->out_buf);
    if (st > 1) { res[0] = QS_GET; return st; }
    return st > worst ? st : worst;
}

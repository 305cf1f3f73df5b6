/* mk_model.c -- the helpers the model kit gives every C model (see mk_model.h): messages
 * (mk_fail), Python's repr of a float (mk_repr) and the parameter checks (mk_check_*), the C side
 * of modelkit/schema.py's.  No FMI in it: a model and these helpers compile and run without any
 * FMU framework (benchmarks/c_loop links them directly). */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1   /* Windows: C99's vsnprintf and strtod (messages, mk_repr), not msvcrt's */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mk_model.h"

int mk_fail(MkError *err, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
    return 1;
}

int mk_check_integer(int v, const char *name, int lo, int hi, MkError *err) {
    if (!(lo <= v && v <= hi)) return mk_fail(err, "%s = %d: must be an integer in [%d, %d]", name, v, lo, hi);
    return 0;
}

int mk_check_finite(double v, const char *name, int nonneg, MkError *err) {
    if (!isfinite(v) || (nonneg && v < 0.0))
        return mk_fail(err, "%s = %s: must be %s", name, MK_REPR(v), nonneg ? ">= 0" : "finite");
    return 0;
}

const char *mk_repr(double x, char buf[32]) {
    char tmp[40], digits[24];
    int nd = 0, exp;
    if (isnan(x)) return strcpy(buf, "nan");
    if (isinf(x)) return strcpy(buf, x > 0 ? "inf" : "-inf");
    for (int p = 0; p <= 17; p++) {   /* the shortest digits that round-trip, as Python's repr */
        snprintf(tmp, sizeof tmp, "%.*e", p, x);
        if (strtod(tmp, NULL) == x) break;
    }
    const char *c = tmp + (tmp[0] == '-');
    for (; *c && *c != 'e'; c++)
        if (*c >= '0' && *c <= '9') digits[nd++] = *c;
    exp = atoi(c + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    char *o = buf;
    if (tmp[0] == '-') *o++ = '-';
    if (exp >= -4 && exp < 16) {   /* Python: fixed notation for 1e-4 <= |x| < 1e16 */
        if (exp < 0) {
            *o++ = '0', *o++ = '.';
            for (int k = 0; k < -exp - 1; k++) *o++ = '0';
            for (int k = 0; k < nd; k++) *o++ = digits[k];
        } else {
            for (int k = 0; k <= exp; k++) *o++ = k < nd ? digits[k] : '0';
            *o++ = '.';
            if (nd > exp + 1) for (int k = exp + 1; k < nd; k++) *o++ = digits[k];
            else *o++ = '0';
        }
        *o = '\0';
    } else {
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            for (int k = 1; k < nd; k++) *o++ = digits[k];
        }
        snprintf(o, 8, "e%c%02d", exp < 0 ? '-' : '+', (exp < 0 ? -exp : exp) % 1000);   /* |exp| <= 324 */
    }
    return buf;
}


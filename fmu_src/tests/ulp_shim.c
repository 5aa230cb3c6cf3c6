/* LD_PRELOAD shim for tests/test_cross.py: pow, exp, log, sin, cos and sincos return
 * glibc's result moved by one unit in the last place (alternately up and
 * down), as another C library's libm may differ from glibc's. Running the host
 * closed loop (ntsmc_fmi_loop) with it measures how far a 10 s loop moves under
 * ulp-level libm differences: the measured basis of the cross-platform
 * tolerance. Test code only, never linked into an FMU. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <string.h>

typedef double (*Fn1)(double);
typedef double (*Fn2)(double, double);
typedef void (*FnSincos)(double, double *, double *);

static unsigned long ulp_calls; /* alternates the direction */

static double moved(double y)
{
    ulp_calls++;
    if (!isfinite(y) || y == 0.0) return y;
    return nextafter(y, (ulp_calls & 1u) ? INFINITY : -INFINITY);
}

static void *next_symbol(const char *name) { return dlsym(RTLD_NEXT, name); }

#define SHIM1(name)                                                                                            \
    double name(double x)                                                                                      \
    {                                                                                                          \
        Fn1 f;                                                                                                 \
        void *p = next_symbol(#name);                                                                          \
        memcpy(&f, &p, sizeof f);                                                                              \
        return moved(f(x));                                                                                    \
    }

SHIM1(exp)
SHIM1(log)
SHIM1(sin)
SHIM1(cos)

double pow(double x, double y)
{
    Fn2 f;
    void *p = next_symbol("pow");
    memcpy(&f, &p, sizeof f);
    return moved(f(x, y));
}

void sincos(double x, double *s, double *c) /* what gcc makes of sin(x) next to cos(x) */
{
    FnSincos f;
    void *p = next_symbol("sincos");
    memcpy(&f, &p, sizeof f);
    f(x, s, c);
    *s = moved(*s);
    *c = moved(*c);
}

/* Counts malloc/calloc/realloc/free while an FMU binary runs 1000 set / get /
 * doStep cycles (each with one refused, logged doStep): the FMU must allocate
 * nothing there (tests/test_memory.py). glibc only: the counters wrap glibc's
 * own allocator entry points, and the program exports them (ENABLE_EXPORTS) so
 * that the FMU's calls bind to them.
 *
 *   ntsmc_alloc_probe FMI LIB TOKEN IN OUT [OPTION...]
 *
 * FMI: 2 or 3; LIB: the FMU binary; TOKEN: its instantiation token (GUID);
 * IN: comma-separated value references of the Real/Float64 inputs set each
 * cycle (at most 4, set to fixed values); OUT: four value references read each
 * cycle. OPTIONs, each one argument:
 *   r:VR=X   a Real/Float64 parameter set before initialization (X: strtod, so "inf" too)
 *   i:VR=N   an Integer/Int32 parameter, likewise
 *   b:VR=0|1 a Boolean parameter, likewise
 *   values=X1,X2,...  the values the inputs are set to (default 1.2,0.4,0.1,-0.1)
 *   every=N  the inputs are set only in the cycles k with k % N == 0: in the
 *            others doStep starts from the inputs of an earlier cycle (with
 *            the controller's compensate_delay, the stale-measurement
 *            prediction runs there)
 * Prints "setup_calls cycle_calls failed" and, for each output j, max |y_j|
 * and the sum of y_j over the cycles (%.17g): what the options did to the
 * computation, for the test to check that each one took effect. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

extern void *__libc_malloc(size_t), *__libc_calloc(size_t, size_t), *__libc_realloc(void *, size_t);
extern void __libc_free(void *);
static long counting = 1, calls, setup_calls;
void *malloc(size_t n) { calls += counting; return __libc_malloc(n); }
void *calloc(size_t a, size_t b) { calls += counting; return __libc_calloc(a, b); }
void *realloc(void *p, size_t n) { calls += counting; return __libc_realloc(p, n); }
void free(void *p) { calls += counting && p; __libc_free(p); }

#define MAX_PARAMS 16
#define CYCLES 1000

typedef struct {
    char kind; /* 'r', 'i' or 'b' */
    unsigned int vr;
    double real;
    int integer;
} Param;

#define SYM(var, name)                                                                                         \
    do {                                                                                                       \
        void *p_ = dlsym(h, name);                                                                             \
        if (!p_) return 2;                                                                                     \
        memcpy(&(var), &p_, sizeof(var));                                                                      \
    } while (0)

static size_t parse_vrs(const char *text, unsigned int *vr, size_t max)
{
    size_t n = 0;
    char *end;
    while (*text && n < max) {
        vr[n++] = (unsigned int)strtoul(text, &end, 10);
        if (end == text) return 0;
        text = *end == ',' ? end + 1 : end;
    }
    return n;
}

/* One OPTION into params[*np], x or *every; 0, or -1 if it is malformed. */
static int parse_option(const char *text, Param *params, size_t *np, double x[4], int *every)
{
    char *end;
    Param *p;
    if (strncmp(text, "values=", 7) == 0) {
        int j;
        text += 7;
        for (j = 0; j < 4 && *text; j++) {
            x[j] = strtod(text, &end);
            if (end == text || (*end && *end != ',')) return -1;
            text = *end ? end + 1 : end;
        }
        return *text ? -1 : 0;
    }
    if (strncmp(text, "every=", 6) == 0) {
        long n = strtol(text + 6, &end, 10);
        if (end == text + 6 || *end || n < 1) return -1;
        *every = (int)n;
        return 0;
    }
    if (*np >= MAX_PARAMS || (text[0] != 'r' && text[0] != 'i' && text[0] != 'b') || text[1] != ':') return -1;
    p = &params[*np];
    p->kind = text[0];
    p->vr = (unsigned int)strtoul(text + 2, &end, 10);
    if (end == text + 2 || *end != '=') return -1;
    text = end + 1;
    if (p->kind == 'r') {
        p->real = strtod(text, &end);
    } else {
        p->integer = (int)strtol(text, &end, 10);
        if (p->kind == 'b' && p->integer != 0 && p->integer != 1) return -1;
    }
    if (end == text || *end) return -1;
    ++*np;
    return 0;
}

static void record(const double y[4], double ymax[4], double ysum[4])
{
    int j;
    for (j = 0; j < 4; j++) {
        const double a = y[j] < 0.0 ? -y[j] : y[j]; /* no libm: the probe links libdl only */
        if (a > ymax[j]) ymax[j] = a;
        ysum[j] += y[j];
    }
}

int main(int argc, char **argv)
{
    void *h;
    unsigned int in[4], out[4];
    size_t nin, np = 0, i;
    Param params[MAX_PARAMS];
    double x[4] = {1.2, 0.4, 0.1, -0.1}, y[4], ymax[4] = {0.0}, ysum[4] = {0.0};
    int k, j, every = 1, failed = 0;
    if (argc < 6) {
        fprintf(stderr, "usage: %s FMI LIB TOKEN IN OUT [r:VR=X | i:VR=N | b:VR=0|1 | values=X,... | every=N]...\n", argv[0]);
        return 2;
    }
    nin = parse_vrs(argv[4], in, 4);
    if (nin == 0 || parse_vrs(argv[5], out, 4) != 4) return 2;
    for (j = 6; j < argc; j++) {
        if (parse_option(argv[j], params, &np, x, &every) != 0) {
            fprintf(stderr, "%s: malformed option %s\n", argv[0], argv[j]);
            return 2;
        }
    }
    h = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!h) return 2;
    if (strcmp(argv[1], "2") == 0) {
        fmi2InstantiateTYPE *inst;
        fmi2SetupExperimentTYPE *setup;
        fmi2EnterInitializationModeTYPE *enter;
        fmi2ExitInitializationModeTYPE *exitInit;
        fmi2SetRealTYPE *set;
        fmi2SetIntegerTYPE *setInt;
        fmi2SetBooleanTYPE *setBool;
        fmi2GetRealTYPE *get;
        fmi2DoStepTYPE *step;
        fmi2CallbackFunctions cb = {NULL, calloc, free, NULL, NULL};
        fmi2Component c;
        SYM(inst, "fmi2Instantiate");
        SYM(setup, "fmi2SetupExperiment");
        SYM(enter, "fmi2EnterInitializationMode");
        SYM(exitInit, "fmi2ExitInitializationMode");
        SYM(set, "fmi2SetReal");
        SYM(setInt, "fmi2SetInteger");
        SYM(setBool, "fmi2SetBoolean");
        SYM(get, "fmi2GetReal");
        SYM(step, "fmi2DoStep");
        c = inst("probe", fmi2CoSimulation, argv[3], "", &cb, 0, 0);
        if (!c) return 3;
        for (i = 0; i < np; i++) {
            const fmi2Integer v = params[i].integer;
            const fmi2Boolean b = params[i].integer;
            fmi2Status st = params[i].kind == 'r'   ? set(c, &params[i].vr, 1, &params[i].real)
                            : params[i].kind == 'i' ? setInt(c, &params[i].vr, 1, &v)
                                                    : setBool(c, &params[i].vr, 1, &b);
            if (st != fmi2OK) return 4;
        }
        if (setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < CYCLES; k++) {
            if (k % every == 0) failed |= set(c, in, nin, x);
            failed |= get(c, out, 4, y);
            record(y, ymax, ysum);
            failed |= step(c, k * 1e-4, 1e-4, 1);
            failed |= (step(c, 0.5, 1e-4, 1) != fmi2Error); /* a refusal, logged: no allocation either */
        }
    } else {
        fmi3InstantiateCoSimulationTYPE *inst;
        fmi3EnterInitializationModeTYPE *enter;
        fmi3ExitInitializationModeTYPE *exitInit;
        fmi3SetFloat64TYPE *set;
        fmi3SetInt32TYPE *setInt;
        fmi3SetBooleanTYPE *setBool;
        fmi3GetFloat64TYPE *get;
        fmi3DoStepTYPE *step;
        fmi3Instance c;
        fmi3Boolean a, b, e;
        fmi3Float64 last;
        SYM(inst, "fmi3InstantiateCoSimulation");
        SYM(enter, "fmi3EnterInitializationMode");
        SYM(exitInit, "fmi3ExitInitializationMode");
        SYM(set, "fmi3SetFloat64");
        SYM(setInt, "fmi3SetInt32");
        SYM(setBool, "fmi3SetBoolean");
        SYM(get, "fmi3GetFloat64");
        SYM(step, "fmi3DoStep");
        c = inst("probe", argv[3], NULL, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
        if (!c) return 3;
        for (i = 0; i < np; i++) {
            const fmi3Int32 v = params[i].integer;
            const fmi3Boolean bv = params[i].integer != 0;
            fmi3Status st = params[i].kind == 'r'   ? set(c, &params[i].vr, 1, &params[i].real, 1)
                            : params[i].kind == 'i' ? setInt(c, &params[i].vr, 1, &v, 1)
                                                    : setBool(c, &params[i].vr, 1, &bv, 1);
            if (st != fmi3OK) return 4;
        }
        if (enter(c, 0, 0.0, 0.0, 0, 0.0) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < CYCLES; k++) {
            if (k % every == 0) failed |= set(c, in, nin, x, nin);
            failed |= get(c, out, 4, y, 4);
            record(y, ymax, ysum);
            failed |= step(c, k * 1e-4, 1e-4, 1, &a, &b, &e, &last);
            failed |= (step(c, 0.5, 1e-4, 1, &a, &b, &e, &last) != fmi3Error);
        }
    }
    counting = 0;
    printf("%ld %ld %d", setup_calls, calls, failed);
    for (j = 0; j < 4; j++) printf(" %.17g %.17g", ymax[j], ysum[j]);
    printf("\n");
    return 0;
}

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
 * cycle (at most 64, set to fixed values); OUT: one to four value references
 * read each cycle. OPTIONs, each one argument:
 *   r:VR=X[,X...]  a Real/Float64 parameter set before initialization (X: strtod,
 *                  so "inf" too; FMI 3.0: several values for an array)
 *   i:VR=N         an Integer/Int32 parameter, likewise
 *   e:VR=N         an Enumeration parameter, likewise (FMI 2.0: fmi2SetInteger, FMI 3.0: fmi3SetInt64)
 *   b:VR=0|1       a Boolean parameter, likewise
 *   c:VR=N         an Int32 structural parameter, set in configuration mode (FMI 3.0)
 *   values=X,...   the values the inputs are set to (default 1.2,0.4,0.1,-0.1 for
 *                  at most four inputs); FMI 2.0: one per input, FMI 3.0: the
 *                  elements of the inputs (arrays) in order
 *   outvalues=N    the number of values OUT holds (FMI 3.0 arrays; at least 4;
 *                  default: one per reference, which must then be four)
 *   every=N        the inputs are set only in the cycles k with k % N == 0: in
 *                  the others doStep starts from the inputs of an earlier cycle
 *                  (with the controller's compensate_delay, the stale-measurement
 *                  prediction runs there)
 * Prints "setup_calls cycle_calls failed" and, for each of the first four output
 * values y_j, max |y_j| and the sum of y_j over the cycles (%.17g): what the
 * options did to the computation, for the test to check that each one took
 * effect. */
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

#define MAX_PARAMS 24
#define MAX_VALUES 64
#define CYCLES 1000

typedef struct {
    char kind; /* 'r', 'i', 'e', 'b' or 'c' */
    unsigned int vr;
    size_t count; /* values of an 'r' parameter */
    double real[MAX_VALUES];
    int integer;
} Param;

typedef struct {
    Param params[MAX_PARAMS];
    size_t np, nx, ny;
    double x[MAX_VALUES];
    int every;
} Options;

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
    return *text ? 0 : n;
}

/* Comma-separated doubles of `text` into x (at most MAX_VALUES); their count, or 0 if malformed. */
static size_t parse_doubles(const char *text, double *x)
{
    size_t n = 0;
    char *end;
    while (*text && n < MAX_VALUES) {
        x[n++] = strtod(text, &end);
        if (end == text || (*end && *end != ',')) return 0;
        text = *end ? end + 1 : end;
    }
    return *text ? 0 : n;
}

/* One OPTION into o; 0, or -1 if it is malformed. */
static int parse_option(const char *text, Options *o)
{
    char *end;
    Param *p;
    if (strncmp(text, "values=", 7) == 0) return (o->nx = parse_doubles(text + 7, o->x)) ? 0 : -1;
    if (strncmp(text, "every=", 6) == 0 || strncmp(text, "outvalues=", 10) == 0) {
        const char *num = strchr(text, '=') + 1;
        long n = strtol(num, &end, 10);
        if (end == num || *end || n < 1 || (text[0] == 'o' && (n < 4 || n > MAX_VALUES))) return -1;
        if (text[0] == 'e') o->every = (int)n;
        else o->ny = (size_t)n;
        return 0;
    }
    if (o->np >= MAX_PARAMS || !strchr("riebc", text[0]) || text[1] != ':') return -1;
    p = &o->params[o->np];
    p->kind = text[0];
    p->vr = (unsigned int)strtoul(text + 2, &end, 10);
    if (end == text + 2 || *end != '=') return -1;
    text = end + 1;
    if (p->kind == 'r') {
        if ((p->count = parse_doubles(text, p->real)) == 0) return -1;
    } else {
        p->integer = (int)strtol(text, &end, 10);
        if (end == text || *end || (p->kind == 'b' && p->integer != 0 && p->integer != 1)) return -1;
    }
    o->np++;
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
    unsigned int in[MAX_VALUES], out[4];
    size_t nin, nout, i;
    Options o;
    double y[MAX_VALUES], ymax[4] = {0.0}, ysum[4] = {0.0};
    const double x0[4] = {1.2, 0.4, 0.1, -0.1};
    int k, j, failed = 0;
    if (argc < 6) {
        fprintf(stderr, "usage: %s FMI LIB TOKEN IN OUT [r:VR=X[,X...] | i:VR=N | b:VR=0|1 | c:VR=N | values=X,... | "
                "outvalues=N | every=N]...\n", argv[0]);
        return 2;
    }
    memset(&o, 0, sizeof o);
    o.every = 1;
    nin = parse_vrs(argv[4], in, MAX_VALUES);
    nout = parse_vrs(argv[5], out, 4);
    for (j = 6; j < argc; j++) {
        if (parse_option(argv[j], &o) != 0) {
            fprintf(stderr, "%s: malformed option %s\n", argv[0], argv[j]);
            return 2;
        }
    }
    if (o.nx == 0 && nin <= 4) {
        memcpy(o.x, x0, sizeof x0);
        o.nx = nin;
    }
    if (o.ny == 0) o.ny = nout;
    if (nin == 0 || nout == 0 || o.nx == 0 || o.ny < 4 || (argv[1][0] == '2' && (o.nx != nin || o.ny != nout))) {
        fprintf(stderr, "%s: IN, OUT, values= or outvalues= do not fit (FMI 2.0: one value per reference; four "
                "output values or more)\n", argv[0]);
        return 2;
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
        for (i = 0; i < o.np; i++) {
            const Param *p = &o.params[i];
            const fmi2Integer v = p->integer;
            const fmi2Boolean b = p->integer;
            fmi2Status st = p->kind == 'r'   ? (p->count == 1 ? set(c, &p->vr, 1, p->real) : fmi2Error)
                            : p->kind == 'i' || p->kind == 'e' ? setInt(c, &p->vr, 1, &v)
                            : p->kind == 'b' ? setBool(c, &p->vr, 1, &b)
                                             : fmi2Error; /* no structural parameters in FMI 2.0 */
            if (st != fmi2OK) return 4;
        }
        if (setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < CYCLES; k++) {
            if (k % o.every == 0) failed |= set(c, in, nin, o.x);
            failed |= get(c, out, nout, y);
            record(y, ymax, ysum);
            failed |= step(c, k * 1e-4, 1e-4, 1);
            failed |= (step(c, 0.5, 1e-4, 1) != fmi2Error); /* a refusal, logged: no allocation either */
        }
    } else {
        fmi3InstantiateCoSimulationTYPE *inst;
        fmi3EnterConfigurationModeTYPE *enterConfig;
        fmi3ExitConfigurationModeTYPE *exitConfig;
        fmi3EnterInitializationModeTYPE *enter;
        fmi3ExitInitializationModeTYPE *exitInit;
        fmi3SetFloat64TYPE *set;
        fmi3SetInt32TYPE *setInt;
        fmi3SetInt64TYPE *setInt64;
        fmi3SetBooleanTYPE *setBool;
        fmi3GetFloat64TYPE *get;
        fmi3DoStepTYPE *step;
        fmi3Instance c;
        fmi3Boolean a, b, e;
        fmi3Float64 last;
        int configured = 0;
        SYM(inst, "fmi3InstantiateCoSimulation");
        SYM(enterConfig, "fmi3EnterConfigurationMode");
        SYM(exitConfig, "fmi3ExitConfigurationMode");
        SYM(enter, "fmi3EnterInitializationMode");
        SYM(exitInit, "fmi3ExitInitializationMode");
        SYM(set, "fmi3SetFloat64");
        SYM(setInt, "fmi3SetInt32");
        SYM(setInt64, "fmi3SetInt64");
        SYM(setBool, "fmi3SetBoolean");
        SYM(get, "fmi3GetFloat64");
        SYM(step, "fmi3DoStep");
        c = inst("probe", argv[3], NULL, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
        if (!c) return 3;
        for (i = 0; i < o.np; i++) { /* the structural parameters first, in configuration mode */
            const Param *p = &o.params[i];
            const fmi3Int32 v = p->integer;
            if (p->kind != 'c') continue;
            if ((!configured && enterConfig(c) != fmi3OK) || setInt(c, &p->vr, 1, &v, 1) != fmi3OK) return 4;
            configured = 1;
        }
        if (configured && exitConfig(c) != fmi3OK) return 4;
        for (i = 0; i < o.np; i++) {
            const Param *p = &o.params[i];
            const fmi3Int32 v = p->integer;
            const fmi3Int64 ev = p->integer;
            const fmi3Boolean bv = p->integer != 0;
            fmi3Status st = p->kind == 'r'   ? set(c, &p->vr, 1, p->real, p->count)
                            : p->kind == 'i' ? setInt(c, &p->vr, 1, &v, 1)
                            : p->kind == 'e' ? setInt64(c, &p->vr, 1, &ev, 1)
                            : p->kind == 'b' ? setBool(c, &p->vr, 1, &bv, 1)
                                             : fmi3OK;
            if (st != fmi3OK) return 4;
        }
        if (enter(c, 0, 0.0, 0.0, 0, 0.0) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < CYCLES; k++) {
            if (k % o.every == 0) failed |= set(c, in, nin, o.x, o.nx);
            failed |= get(c, out, nout, y, o.ny);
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

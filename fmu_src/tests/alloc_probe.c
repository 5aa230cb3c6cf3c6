/* Counts malloc/calloc/realloc/free while an FMU binary runs 1000 set / get /
 * doStep cycles (each with one refused, logged doStep): the FMU must allocate
 * nothing there (tests/test_fmu.py). glibc only: the counters wrap glibc's own
 * allocator entry points, and the program exports them (ENABLE_EXPORTS) so
 * that the FMU's calls bind to them.
 *
 *   ntsmc_alloc_probe FMI LIB TOKEN IN OUT
 *
 * FMI: 2 or 3; LIB: the FMU binary; TOKEN: its instantiation token (GUID);
 * IN: comma-separated value references of the Real/Float64 inputs set each
 * cycle (at most 4, set to fixed values); OUT: four value references read each
 * cycle. Prints "setup_calls cycle_calls failed". */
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

int main(int argc, char **argv)
{
    void *h;
    unsigned int in[4], out[4];
    size_t nin;
    double x[4] = {1.2, 0.4, 0.1, -0.1}, y[4];
    int k, failed = 0;
    if (argc != 6) {
        fprintf(stderr, "usage: %s FMI LIB TOKEN IN OUT\n", argv[0]);
        return 2;
    }
    nin = parse_vrs(argv[4], in, 4);
    if (nin == 0 || parse_vrs(argv[5], out, 4) != 4) return 2;
    h = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!h) return 2;
    if (strcmp(argv[1], "2") == 0) {
        fmi2InstantiateTYPE *inst;
        fmi2SetupExperimentTYPE *setup;
        fmi2EnterInitializationModeTYPE *enter;
        fmi2ExitInitializationModeTYPE *exitInit;
        fmi2SetRealTYPE *set;
        fmi2GetRealTYPE *get;
        fmi2DoStepTYPE *step;
        fmi2CallbackFunctions cb = {NULL, calloc, free, NULL, NULL};
        fmi2Component c;
        SYM(inst, "fmi2Instantiate");
        SYM(setup, "fmi2SetupExperiment");
        SYM(enter, "fmi2EnterInitializationMode");
        SYM(exitInit, "fmi2ExitInitializationMode");
        SYM(set, "fmi2SetReal");
        SYM(get, "fmi2GetReal");
        SYM(step, "fmi2DoStep");
        c = inst("probe", fmi2CoSimulation, argv[3], "", &cb, 0, 0);
        if (!c || setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < 1000; k++) {
            failed |= set(c, in, nin, x);
            failed |= get(c, out, 4, y);
            failed |= step(c, k * 1e-4, 1e-4, 1);
            failed |= (step(c, 0.5, 1e-4, 1) != fmi2Error); /* a refusal, logged: no allocation either */
        }
    } else {
        fmi3InstantiateCoSimulationTYPE *inst;
        fmi3EnterInitializationModeTYPE *enter;
        fmi3ExitInitializationModeTYPE *exitInit;
        fmi3SetFloat64TYPE *set;
        fmi3GetFloat64TYPE *get;
        fmi3DoStepTYPE *step;
        fmi3Instance c;
        fmi3Boolean a, b, e;
        fmi3Float64 last;
        SYM(inst, "fmi3InstantiateCoSimulation");
        SYM(enter, "fmi3EnterInitializationMode");
        SYM(exitInit, "fmi3ExitInitializationMode");
        SYM(set, "fmi3SetFloat64");
        SYM(get, "fmi3GetFloat64");
        SYM(step, "fmi3DoStep");
        c = inst("probe", argv[3], NULL, 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
        if (!c || enter(c, 0, 0.0, 0.0, 0, 0.0) || exitInit(c)) return 3;
        setup_calls = calls;
        calls = 0;
        for (k = 0; k < 1000; k++) {
            failed |= set(c, in, nin, x, nin);
            failed |= get(c, out, 4, y, 4);
            failed |= step(c, k * 1e-4, 1e-4, 1, &a, &b, &e, &last);
            failed |= (step(c, 0.5, 1e-4, 1, &a, &b, &e, &last) != fmi3Error);
        }
    }
    counting = 0;
    printf("%ld %ld %d\n", setup_calls, calls, failed);
    return 0;
}

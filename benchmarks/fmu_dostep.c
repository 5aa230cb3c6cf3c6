/* Cost of an FMU's doStep measured from C, as an FMI importer written in C
 * would see it: loads the FMU binary with dlopen, instantiates it through the
 * FMI API (FMI_VERSION 2 or 3), and times
 *   doStep: fmi*DoStep alone, inputs unchanged: the work of the step itself
 *           (controller: for ST-NTSMC s_k at the new time and the z update; the
 *           other laws have no state, and their outputs are computed when read;
 *           plant: the RK4 steps), and
 *   cycle:  set the inputs, get the outputs, doStep: what a master pays per
 *           communication step (controller: set q, qdot (4 values), get tau, s,
 *           e, edot, z (10 values), the law included; plant: set tau (2), get
 *           q, qdot (4)).
 * Compiled and run by bench_fmu.py.
 *
 * usage: fmu_dostep BINARY TOKEN LAW VR_LAW VR_IN VR_OUT STEPS REPEATS [N_IN N_OUT [WHAT]]
 * (VR_LAW: the law's value reference; FMI 3.0 sets it through fmi3SetInt32, or with the suffix ":64"
 * through fmi3SetInt64, as an FMI 3.0 Enumeration is set; FMI 2.0 ignores the suffix: an Enumeration is
 * an Integer there;
 * VR_IN: first of the N_IN contiguous inputs, 4 by default; VR_OUT: first of
 * the N_OUT contiguous outputs, 10 by default; LAW < 0: no law to set, the
 * plant; WHAT: both (default), doStep or cycle, the loops to run, so that an
 * instruction counter sees one of them alone). Prints one JSON object: ns per
 * call for each repeat (wall clock, and CPU time as doStep_cpu_ns,
 * cycle_cpu_ns; 0 for a loop not run); REPEATS <= 64. */
#define _POSIX_C_SOURCE 199309L

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if FMI_VERSION == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

#define LOAD(h, var, name)                                                                                     \
    do {                                                                                                       \
        *(void **)(&(var)) = dlsym((h), (name));                                                               \
        if (!(var)) {                                                                                          \
            fprintf(stderr, "missing %s\n", (name));                                                           \
            return 2;                                                                                          \
        }                                                                                                      \
    } while (0)

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* CPU time of this process: on a shared machine it leaves out the waits for a core. */
static double cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

#define MAX_REPEATS 64
static double wall_ns[2][MAX_REPEATS], used_ns[2][MAX_REPEATS]; /* [doStep, cycle][repeat] */

static void print_list(const char *name, const double *v, int n, int last)
{
    int i;
    printf("\"%s\": [", name);
    for (i = 0; i < n; i++) printf("%s%.2f", i ? ", " : "", v[i]);
    printf("]%s", last ? "" : ", ");
}

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)status;
    fprintf(stderr, "[%s %s] %s\n", name, category, message);
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env, (void)status;
    fprintf(stderr, "[%s] %s\n", category, message);
}
#endif

int main(int argc, char **argv)
{
    void *h;
    int law, law64, r, k, steps, repeats, n_in = 4, n_out = 10, run_dostep = 1, run_cycle = 1;
    unsigned int vr_law, vr_in[4], vr_out[10];
    double ts = 1e-4, x[4] = {1.3, 0.3, 0.0, 0.0}, y[10], check = 0.0;
    int i, failed = 0;
    long n = 0; /* communication points t_n = n ts, as a master computes them */

    if (argc != 9 && argc != 11 && argc != 12) {
        fprintf(stderr, "usage: %s BINARY TOKEN LAW VR_LAW VR_IN VR_OUT STEPS REPEATS [N_IN N_OUT [WHAT]]\n", argv[0]);
        return 2;
    }
    if (argc == 12) {
        if (strcmp(argv[11], "doStep") == 0) {
            run_cycle = 0;
        } else if (strcmp(argv[11], "cycle") == 0) {
            run_dostep = 0;
        } else if (strcmp(argv[11], "both") != 0) {
            fprintf(stderr, "WHAT must be both, doStep or cycle\n");
            return 2;
        }
    }
    if (argc >= 11) {
        n_in = atoi(argv[9]);
        n_out = atoi(argv[10]);
        if (n_in < 1 || n_in > 4 || n_out < 1 || n_out > 10) {
            fprintf(stderr, "N_IN must be in 1..4 and N_OUT in 1..10\n");
            return 2;
        }
    }
    law = atoi(argv[3]);
    vr_law = (unsigned)atoi(argv[4]);
    law64 = strstr(argv[4], ":64") != NULL;
    for (i = 0; i < 4; i++) vr_in[i] = (unsigned)atoi(argv[5]) + (unsigned)i;
    for (i = 0; i < 10; i++) vr_out[i] = (unsigned)atoi(argv[6]) + (unsigned)i;
    if (law < 0) { /* the plant: its input is a torque */
        x[0] = 1.0;
        x[1] = -2.0;
    }
    steps = atoi(argv[7]);
    repeats = atoi(argv[8]);
    if (repeats < 1 || repeats > MAX_REPEATS) {
        fprintf(stderr, "REPEATS must be in 1..%d\n", MAX_REPEATS);
        return 2;
    }
    h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }

#if FMI_VERSION == 2
    {
        fmi2InstantiateTYPE *inst;
        fmi2SetIntegerTYPE *setInt;
        fmi2SetupExperimentTYPE *setup;
        fmi2EnterInitializationModeTYPE *enter;
        fmi2ExitInitializationModeTYPE *exitInit;
        fmi2SetRealTYPE *setReal;
        fmi2GetRealTYPE *getReal;
        fmi2DoStepTYPE *doStep;
        fmi2FreeInstanceTYPE *freeInst;
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
        fmi2Component c;
        const fmi2Integer lawv = law;
        (void)law64; /* an Enumeration is an Integer in FMI 2.0 */
        LOAD(h, inst, "fmi2Instantiate");
        LOAD(h, setInt, "fmi2SetInteger");
        LOAD(h, setup, "fmi2SetupExperiment");
        LOAD(h, enter, "fmi2EnterInitializationMode");
        LOAD(h, exitInit, "fmi2ExitInitializationMode");
        LOAD(h, setReal, "fmi2SetReal");
        LOAD(h, getReal, "fmi2GetReal");
        LOAD(h, doStep, "fmi2DoStep");
        LOAD(h, freeInst, "fmi2FreeInstance");
        c = inst("bench", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
        if (!c || (law >= 0 && setInt(c, &vr_law, 1, &lawv)) || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
            enter(c) || exitInit(c) || setReal(c, vr_in, (size_t)n_in, x))
            return 3;
        for (r = 0; r < repeats && run_dostep; r++) {
            const double t0 = now_ns(), c0 = cpu_ns();
            for (k = 0; k < steps; k++, n++) failed |= doStep(c, (double)n * ts, ts, fmi2True);
            used_ns[0][r] = (cpu_ns() - c0) / steps;
            wall_ns[0][r] = (now_ns() - t0) / steps;
        }
        for (r = 0; r < repeats && run_cycle; r++) {
            const double t0 = now_ns(), c0 = cpu_ns();
            for (k = 0; k < steps; k++, n++) {
                x[0] = (law >= 0 ? 1.3 : 1.0) + 1e-3 * sin(1e-3 * k); /* inputs that change, as in a loop */
                failed |= setReal(c, vr_in, (size_t)n_in, x);
                failed |= getReal(c, vr_out, (size_t)n_out, y);
                check += y[0];
                failed |= doStep(c, (double)n * ts, ts, fmi2True);
            }
            used_ns[1][r] = (cpu_ns() - c0) / steps;
            wall_ns[1][r] = (now_ns() - t0) / steps;
        }
        freeInst(c);
    }
#else
    {
        fmi3InstantiateCoSimulationTYPE *inst;
        fmi3SetInt32TYPE *setInt;
        fmi3SetInt64TYPE *setInt64;
        fmi3EnterInitializationModeTYPE *enter;
        fmi3ExitInitializationModeTYPE *exitInit;
        fmi3SetFloat64TYPE *setReal;
        fmi3GetFloat64TYPE *getReal;
        fmi3DoStepTYPE *doStep;
        fmi3FreeInstanceTYPE *freeInst;
        fmi3Instance c;
        const fmi3Int32 lawv = law;
        const fmi3Int64 lawv64 = law;
        fmi3Boolean ev, term, early;
        fmi3Float64 last;
        LOAD(h, inst, "fmi3InstantiateCoSimulation");
        LOAD(h, setInt, "fmi3SetInt32");
        LOAD(h, setInt64, "fmi3SetInt64");
        LOAD(h, enter, "fmi3EnterInitializationMode");
        LOAD(h, exitInit, "fmi3ExitInitializationMode");
        LOAD(h, setReal, "fmi3SetFloat64");
        LOAD(h, getReal, "fmi3GetFloat64");
        LOAD(h, doStep, "fmi3DoStep");
        LOAD(h, freeInst, "fmi3FreeInstance");
        c = inst("bench", argv[2], NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger, NULL);
        if (!c || (law >= 0 && (law64 ? setInt64(c, &vr_law, 1, &lawv64, 1) : setInt(c, &vr_law, 1, &lawv, 1))) ||
            enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) ||
            exitInit(c) || setReal(c, vr_in, (size_t)n_in, x, (size_t)n_in))
            return 3;
        for (r = 0; r < repeats && run_dostep; r++) {
            const double t0 = now_ns(), c0 = cpu_ns();
            for (k = 0; k < steps; k++, n++)
                failed |= doStep(c, (double)n * ts, ts, fmi3True, &ev, &term, &early, &last);
            used_ns[0][r] = (cpu_ns() - c0) / steps;
            wall_ns[0][r] = (now_ns() - t0) / steps;
        }
        for (r = 0; r < repeats && run_cycle; r++) {
            const double t0 = now_ns(), c0 = cpu_ns();
            for (k = 0; k < steps; k++, n++) {
                x[0] = (law >= 0 ? 1.3 : 1.0) + 1e-3 * sin(1e-3 * k);
                failed |= setReal(c, vr_in, (size_t)n_in, x, (size_t)n_in);
                failed |= getReal(c, vr_out, (size_t)n_out, y, (size_t)n_out);
                check += y[0];
                failed |= doStep(c, (double)n * ts, ts, fmi3True, &ev, &term, &early, &last);
            }
            used_ns[1][r] = (cpu_ns() - c0) / steps;
            wall_ns[1][r] = (now_ns() - t0) / steps;
        }
        freeInst(c);
    }
#endif
    printf("{");
    print_list("doStep_ns", wall_ns[0], repeats, 0);
    print_list("cycle_ns", wall_ns[1], repeats, 0);
    print_list("doStep_cpu_ns", used_ns[0], repeats, 0);
    print_list("cycle_cpu_ns", used_ns[1], repeats, 0);
    printf("\"failed\": %d, \"checksum_finite\": %d}\n", failed != 0, isfinite(check) ? 1 : 0);
    dlclose(h);
    return failed ? 4 : 0;
}

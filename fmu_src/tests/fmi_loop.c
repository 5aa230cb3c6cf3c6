/* The closed loop of a controller FMU binary and a plant FMU binary, loaded at
 * run time (dlopen / LoadLibrary) and coupled as ntsmc.fmu.cosimulate couples
 * them: at t_k = k Ts set the controller's q, qdot from the plant, get tau,
 * step the controller, set the plant's tau, step the plant over [t_k, t_k+1).
 * Every parameter keeps its modelDescription default except the law.
 *
 * Built for every platform the FMUs carry (tests.cmake, cross.cmake), so that
 * each platform's binaries are run, not only built: natively, under wine
 * (Windows) and under qemu-user (aarch64 Linux) by tests/test_cross.py.
 *
 *   ntsmc_fmi_loop FMI CTRL_LIB CTRL_TOKEN PLANT_LIB PLANT_TOKEN VR_LAW
 *                  CTRL_IN CTRL_OUT PLANT_IN PLANT_OUT T TS EVERY LAWS
 *
 * FMI: 2 or 3. VR_LAW: value reference of the controller's Enumeration `law`.
 * CTRL_IN: the four value references q[1],q[2],qdot[1],qdot[2] of the
 * controller; CTRL_OUT: its tau[1],tau[2]; PLANT_IN: the plant's tau[1],tau[2];
 * PLANT_OUT: its q[1],q[2],qdot[1],qdot[2] (comma-separated lists). T, TS: the
 * experiment's length and communication step (s). EVERY: print every EVERY-th
 * step (and the last). LAWS: comma-separated law indices, each run in turn.
 *
 * Output: one line per printed step, "law k q1 q2 qdot1 qdot2 tau1 tau2" with
 * 17 significant digits (they round-trip a double). Exit status 0, or 1 with
 * the reason on stderr (a refused call, a missing symbol, a bad argument). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol_address(Library lib, const char *name, void (**fn)(void))
{
    /* FARPROC to a generic function pointer: no object-pointer conversion */
    *fn = (void (*)(void))GetProcAddress(lib, name);
    return NULL;
}
static void close_library(Library lib) { FreeLibrary(lib); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol_address(Library lib, const char *name, void (**fn)(void))
{
    void *p = dlsym(lib, name);
    memcpy(fn, &p, sizeof *fn); /* POSIX: a function's address as a data pointer */
    return p;
}
static void close_library(Library lib) { dlclose(lib); }
#endif

static int fail(const char *what, const char *detail)
{
    fprintf(stderr, "ntsmc_fmi_loop: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

/* the address of FMI function `name` in lib, or exit 1 */
static void (*need(Library lib, const char *name))(void)
{
    void (*fn)(void) = NULL;
    (void)symbol_address(lib, name, &fn);
    if (!fn) {
        fail("missing FMI function", name);
        exit(1);
    }
    return fn;
}

#define SYM(lib, var, name)                                                                                    \
    do {                                                                                                       \
        void (*fn_)(void) = need(lib, name);                                                                   \
        memcpy(&(var), &fn_, sizeof(var));                                                                     \
    } while (0)

static int parse_vrs(const char *text, unsigned int *vr, int n)
{
    int i;
    char *end;
    for (i = 0; i < n; i++) {
        unsigned long v = strtoul(text, &end, 10);
        if (end == text || (i < n - 1 && *end != ',') || (i == n - 1 && *end != '\0')) return 0;
        vr[i] = (unsigned int)v;
        text = end + 1;
    }
    return 1;
}

/* ---- FMI 2.0 ------------------------------------------------------------ */

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    va_list args;
    (void)env;
    if (status < fmi2Warning) return;
    fprintf(stderr, "[%s %s] ", name ? name : "?", category ? category : "?");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Api2;

static void load2(Library lib, Api2 *a)
{
    SYM(lib, a->instantiate, "fmi2Instantiate");
    SYM(lib, a->setup, "fmi2SetupExperiment");
    SYM(lib, a->enter, "fmi2EnterInitializationMode");
    SYM(lib, a->exit_init, "fmi2ExitInitializationMode");
    SYM(lib, a->set_real, "fmi2SetReal");
    SYM(lib, a->get_real, "fmi2GetReal");
    SYM(lib, a->set_integer, "fmi2SetInteger");
    SYM(lib, a->do_step, "fmi2DoStep");
    SYM(lib, a->terminate, "fmi2Terminate");
    SYM(lib, a->free_instance, "fmi2FreeInstance");
}

/* ---- FMI 3.0 ------------------------------------------------------------ */

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    if (status >= fmi3Warning) fprintf(stderr, "[%s] %s\n", category ? category : "?", message ? message : "");
}

typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set_real;
    fmi3GetFloat64TYPE *get_real;
    fmi3SetInt64TYPE *set_integer; /* law is an Enumeration: FMI 3.0 sets it through fmi3SetInt64 */
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} Api3;

static void load3(Library lib, Api3 *a)
{
    SYM(lib, a->instantiate, "fmi3InstantiateCoSimulation");
    SYM(lib, a->enter, "fmi3EnterInitializationMode");
    SYM(lib, a->exit_init, "fmi3ExitInitializationMode");
    SYM(lib, a->set_real, "fmi3SetFloat64");
    SYM(lib, a->get_real, "fmi3GetFloat64");
    SYM(lib, a->set_integer, "fmi3SetInt64");
    SYM(lib, a->do_step, "fmi3DoStep");
    SYM(lib, a->terminate, "fmi3Terminate");
    SYM(lib, a->free_instance, "fmi3FreeInstance");
}

/* ---- the loop ----------------------------------------------------------- */

typedef struct {
    int fmi;
    Library ctrl_lib, plant_lib;
    const char *ctrl_token, *plant_token;
    unsigned int vr_law, c_in[4], c_out[2], p_in[2], p_out[4];
    double T, Ts;
    long every;
} Setup;

static void print_row(int law, long k, const double *x, const double *u)
{
    printf("%d %ld %.17g %.17g %.17g %.17g %.17g %.17g\n", law, k, x[0], x[1], x[2], x[3], u[0], u[1]);
}

static int run2(const Setup *s, int law)
{
    Api2 c, p;
    fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};
    fmi2Component ci, pi;
    fmi2Integer law_value = law;
    double x[4], u[2], t;
    long k, K = (long)(s->T / s->Ts + 0.5);
    load2(s->ctrl_lib, &c);
    load2(s->plant_lib, &p);
    ci = c.instantiate("controller", fmi2CoSimulation, s->ctrl_token, "", &cb, fmi2False, fmi2False);
    pi = p.instantiate("plant", fmi2CoSimulation, s->plant_token, "", &cb, fmi2False, fmi2False);
    if (!ci || !pi) return fail("fmi2Instantiate failed", NULL);
    if (c.set_integer(ci, &s->vr_law, 1, &law_value) != fmi2OK) return fail("setting the law refused", NULL);
    if (c.setup(ci, fmi2False, 0.0, 0.0, fmi2True, (double)K * s->Ts) || c.enter(ci) || c.exit_init(ci))
        return fail("initializing the controller failed", NULL);
    if (p.setup(pi, fmi2False, 0.0, 0.0, fmi2True, (double)K * s->Ts) || p.enter(pi) || p.exit_init(pi))
        return fail("initializing the plant failed", NULL);
    if (p.get_real(pi, s->p_out, 4, x)) return fail("reading the plant's initial state failed", NULL);
    for (k = 0;; k++) {
        if (c.set_real(ci, s->c_in, 4, x) || c.get_real(ci, s->c_out, 2, u))
            return fail("setting q, qdot / getting tau refused", NULL);
        if (k % s->every == 0 || k == K) print_row(law, k, x, u);
        if (k == K) break;
        t = (double)k * s->Ts;
        if (c.do_step(ci, t, s->Ts, fmi2True)) return fail("the controller's step failed", NULL);
        if (p.set_real(pi, s->p_in, 2, u) || p.do_step(pi, t, s->Ts, fmi2True) || p.get_real(pi, s->p_out, 4, x))
            return fail("the plant's step failed", NULL);
    }
    c.terminate(ci);
    p.terminate(pi);
    c.free_instance(ci);
    p.free_instance(pi);
    return 0;
}

static int run3(const Setup *s, int law)
{
    Api3 c, p;
    fmi3Instance ci, pi;
    fmi3Int64 law_value = law;
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    double x[4], u[2], t;
    long k, K = (long)(s->T / s->Ts + 0.5);
    load3(s->ctrl_lib, &c);
    load3(s->plant_lib, &p);
    ci = c.instantiate("controller", s->ctrl_token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                       logger3, NULL);
    pi = p.instantiate("plant", s->plant_token, NULL, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                       logger3, NULL);
    if (!ci || !pi) return fail("fmi3InstantiateCoSimulation failed", NULL);
    if (c.set_integer(ci, &s->vr_law, 1, &law_value, 1) != fmi3OK) return fail("setting the law refused", NULL);
    if (c.enter(ci, fmi3False, 0.0, 0.0, fmi3True, (double)K * s->Ts) || c.exit_init(ci))
        return fail("initializing the controller failed", NULL);
    if (p.enter(pi, fmi3False, 0.0, 0.0, fmi3True, (double)K * s->Ts) || p.exit_init(pi))
        return fail("initializing the plant failed", NULL);
    if (p.get_real(pi, s->p_out, 4, x, 4)) return fail("reading the plant's initial state failed", NULL);
    for (k = 0;; k++) {
        if (c.set_real(ci, s->c_in, 4, x, 4) || c.get_real(ci, s->c_out, 2, u, 2))
            return fail("setting q, qdot / getting tau refused", NULL);
        if (k % s->every == 0 || k == K) print_row(law, k, x, u);
        if (k == K) break;
        t = (double)k * s->Ts;
        if (c.do_step(ci, t, s->Ts, fmi3True, &event, &terminate, &early, &last))
            return fail("the controller's step failed", NULL);
        if (p.set_real(pi, s->p_in, 2, u, 2) || p.do_step(pi, t, s->Ts, fmi3True, &event, &terminate, &early, &last) ||
            p.get_real(pi, s->p_out, 4, x, 4))
            return fail("the plant's step failed", NULL);
    }
    c.terminate(ci);
    p.terminate(pi);
    c.free_instance(ci);
    p.free_instance(pi);
    return 0;
}

int main(int argc, char **argv)
{
    Setup s;
    const char *laws;
    char *end;
    if (argc != 15) {
        fprintf(stderr, "usage: %s FMI CTRL_LIB CTRL_TOKEN PLANT_LIB PLANT_TOKEN VR_LAW CTRL_IN CTRL_OUT PLANT_IN "
                        "PLANT_OUT T TS EVERY LAWS\n",
                argv[0]);
        return 2;
    }
    s.fmi = atoi(argv[1]);
    if (s.fmi != 2 && s.fmi != 3) return fail("FMI must be 2 or 3, got", argv[1]);
    s.ctrl_token = argv[3];
    s.plant_token = argv[5];
    s.vr_law = (unsigned int)strtoul(argv[6], NULL, 10);
    if (!parse_vrs(argv[7], s.c_in, 4) || !parse_vrs(argv[8], s.c_out, 2) || !parse_vrs(argv[9], s.p_in, 2) ||
        !parse_vrs(argv[10], s.p_out, 4))
        return fail("a value reference list is malformed", NULL);
    s.T = strtod(argv[11], NULL);
    s.Ts = strtod(argv[12], NULL);
    s.every = strtol(argv[13], NULL, 10);
    if (!(s.T > 0.0) || !(s.Ts > 0.0) || s.every < 1) return fail("T, TS and EVERY must be positive", NULL);
    s.ctrl_lib = open_library(argv[2]);
    if (!s.ctrl_lib) return fail("cannot load the controller binary", argv[2]);
    s.plant_lib = open_library(argv[4]);
    if (!s.plant_lib) return fail("cannot load the plant binary", argv[4]);
    for (laws = argv[14]; *laws;) {
        long law = strtol(laws, &end, 10);
        if (end == laws) return fail("LAWS must be comma-separated integers, got", argv[14]);
        if ((s.fmi == 2 ? run2(&s, (int)law) : run3(&s, (int)law)) != 0) return 1;
        laws = *end == ',' ? end + 1 : end;
    }
    fflush(stdout);
    close_library(s.ctrl_lib);
    close_library(s.plant_lib);
    return 0;
}

/* A long instantiate / set up / step / get / set / FMU state / free loop over
 * one FMU, for the memory checkers (tests/test_memory.py): built from the
 * FMU's own sources together with one model's config.h and one of
 * fmi2Functions.c / fmi3Functions.c (-DFMI_VERSION=2|3), once with
 * AddressSanitizer + UndefinedBehaviorSanitizer and once plainly for valgrind.
 *
 *     fmi_cycle [cycles]      (default 10000)
 *
 * Each cycle makes two instances and drives them, interleaved, through a
 * normal run and through refused calls (wrong order, bad values, a corrupt FMU
 * state), restores and replays a saved state, resets, and frees everything.
 * Every status is compared with the one the standard prescribes; the program
 * prints one summary line and exits 0 only if all of them matched, every
 * output was finite, every refusal was logged and every replay was identical. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

#if FMI_VERSION == 2
#include "fmi2Functions.h"
typedef fmi2Component Instance;
typedef fmi2FMUstate State;
#define S_OK fmi2OK
#define S_ERROR fmi2Error
#else
#include "fmi3Functions.h"
typedef fmi3Instance Instance;
typedef fmi3FMUState State;
#define S_OK fmi3OK
#define S_ERROR fmi3Error
#endif

#if defined(NTSMC_CONTROLLER_CONFIG_H)
static const unsigned int INPUTS[] = {vr_q, vr_q + 1, vr_qdot, vr_qdot + 1};
static const unsigned int OUTPUTS[] = {vr_tau, vr_tau + 1, vr_s, vr_s + 1, vr_e, vr_e + 1, vr_edot, vr_edot + 1,
                                       vr_z, vr_z + 1};
static const unsigned int TUNABLE = vr_alpha; /* valid in (0, 1) */
static const unsigned int FIXED_INT = vr_law;
#define N_FIXED_INT_VALUES 5
#else
static const unsigned int INPUTS[] = {vr_tau, vr_tau + 1};
static const unsigned int OUTPUTS[] = {vr_q, vr_q + 1, vr_qdot, vr_qdot + 1};
static const unsigned int TUNABLE = vr_h_max; /* valid > 0 */
#endif
#define N_IN (sizeof INPUTS / sizeof INPUTS[0])
#define N_OUT (sizeof OUTPUTS / sizeof OUTPUTS[0])

#define STEPS 4
#define H 1e-3

typedef struct {
    long messages, errors;
} Environment;

static long failures;

#define EXPECT(call, expected)                                                                                  \
    do {                                                                                                       \
        int status_ = (int)(call);                                                                             \
        if (status_ != (int)(expected)) {                                                                      \
            if (failures < 20)                                                                                 \
                fprintf(stderr, "%s:%d: %s returned %d, expected %d\n", __FILE__, __LINE__, #call, status_,    \
                        (int)(expected));                                                                      \
            failures++;                                                                                        \
        }                                                                                                      \
    } while (0)

#define CHECK(cond, what)                                                                                       \
    do {                                                                                                       \
        if (!(cond)) {                                                                                         \
            if (failures < 20) fprintf(stderr, "%s:%d: %s\n", __FILE__, __LINE__, what);                       \
            failures++;                                                                                        \
        }                                                                                                      \
    } while (0)

/* ---- logging: the message is formatted (FMI 2.0: it is a printf format) so
 * that the checkers see every byte of it ----------------------------------- */

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char text[2048];
    va_list args;
    Environment *e = (Environment *)env;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    e->messages++;
    if (status >= fmi2Error) e->errors++;
    (void)name, (void)category;
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    char text[2048];
    Environment *e = (Environment *)env;
    snprintf(text, sizeof text, "%s: %s", category, message);
    e->messages++;
    if (status >= fmi3Error) e->errors++;
}
#endif

/* ---- the API, one spelling for both versions ----------------------------- */

#if FMI_VERSION == 2
static const fmi2CallbackFunctions *callbacks(Environment *env)
{
    static fmi2CallbackFunctions cb[2];
    static int next;
    fmi2CallbackFunctions *c = &cb[next++ % 2];
    c->logger = logger;
    c->allocateMemory = calloc;
    c->freeMemory = free;
    c->stepFinished = NULL;
    c->componentEnvironment = env;
    return c;
}
#endif

static Instance instantiate(const char *name, const char *token, Environment *env)
{
#if FMI_VERSION == 2
    return fmi2Instantiate(name, fmi2CoSimulation, token, "file:///nonexistent/resources", callbacks(env), fmi2False,
                           fmi2False);
#else
    return fmi3InstantiateCoSimulation(name, token, "/nonexistent/resources/", fmi3False, fmi3False, fmi3False,
                                       fmi3False, NULL, 0, env, logger, NULL);
#endif
}

static int enter(Instance c, double t0)
{
#if FMI_VERSION == 2
    int s = fmi2SetupExperiment(c, fmi2False, 0.0, t0, fmi2False, 0.0);
    if (s != fmi2OK) return s;
    return fmi2EnterInitializationMode(c);
#else
    return fmi3EnterInitializationMode(c, fmi3False, 0.0, t0, fmi3False, 0.0);
#endif
}

static int exit_init(Instance c)
{
#if FMI_VERSION == 2
    return fmi2ExitInitializationMode(c);
#else
    return fmi3ExitInitializationMode(c);
#endif
}

static int set_real(Instance c, const unsigned int *vr, size_t n, const double *v)
{
#if FMI_VERSION == 2
    return fmi2SetReal(c, vr, n, v);
#else
    return fmi3SetFloat64(c, vr, n, v, n);
#endif
}

static int get_real(Instance c, const unsigned int *vr, size_t n, double *v)
{
#if FMI_VERSION == 2
    return fmi2GetReal(c, vr, n, v);
#else
    return fmi3GetFloat64(c, vr, n, v, n);
#endif
}

#if defined(NTSMC_CONTROLLER_CONFIG_H)
static int set_int(Instance c, unsigned int vr, int v)
{
#if FMI_VERSION == 2
    fmi2Integer x = v;
    return fmi2SetInteger(c, &vr, 1, &x);
#else
    fmi3Int64 x = v; /* law is an Enumeration: FMI 3.0 sets it through fmi3SetInt64 */
    return fmi3SetInt64(c, &vr, 1, &x, 1);
#endif
}
#endif

static int do_step(Instance c, double t, double h)
{
#if FMI_VERSION == 2
    return fmi2DoStep(c, t, h, fmi2True);
#else
    fmi3Boolean event_needed, terminate_requested, early_return;
    fmi3Float64 last;
    return fmi3DoStep(c, t, h, fmi3True, &event_needed, &terminate_requested, &early_return, &last);
#endif
}

static int get_state(Instance c, State *s)
{
#if FMI_VERSION == 2
    return fmi2GetFMUstate(c, s);
#else
    return fmi3GetFMUState(c, s);
#endif
}

static int set_state(Instance c, State s)
{
#if FMI_VERSION == 2
    return fmi2SetFMUstate(c, s);
#else
    return fmi3SetFMUState(c, s);
#endif
}

static int free_state(Instance c, State *s)
{
#if FMI_VERSION == 2
    return fmi2FreeFMUstate(c, s);
#else
    return fmi3FreeFMUState(c, s);
#endif
}

static int state_size(Instance c, State s, size_t *n)
{
#if FMI_VERSION == 2
    return fmi2SerializedFMUstateSize(c, s, n);
#else
    return fmi3SerializedFMUStateSize(c, s, n);
#endif
}

static int serialize(Instance c, State s, unsigned char *buf, size_t n)
{
#if FMI_VERSION == 2
    return fmi2SerializeFMUstate(c, s, (fmi2Byte *)buf, n);
#else
    return fmi3SerializeFMUState(c, s, buf, n);
#endif
}

static int deserialize(Instance c, const unsigned char *buf, size_t n, State *s)
{
#if FMI_VERSION == 2
    return fmi2DeSerializeFMUstate(c, (const fmi2Byte *)buf, n, s);
#else
    return fmi3DeserializeFMUState(c, buf, n, s);
#endif
}

static int terminate(Instance c)
{
#if FMI_VERSION == 2
    return fmi2Terminate(c);
#else
    return fmi3Terminate(c);
#endif
}

static int reset(Instance c)
{
#if FMI_VERSION == 2
    return fmi2Reset(c);
#else
    return fmi3Reset(c);
#endif
}

static void free_instance(Instance c)
{
#if FMI_VERSION == 2
    fmi2FreeInstance(c);
#else
    fmi3FreeInstance(c);
#endif
}

/* ---- one cycle ------------------------------------------------------------- */

static void inputs_at(long cycle, int k, double *u)
{
    size_t i;
    for (i = 0; i < N_IN; i++) u[i] = 0.5 * sin(0.37 * (double)cycle + 1.3 * (double)k + (double)i);
}

static int all_finite(const double *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Refused calls must be logged: the error count of env grows. */
#define EXPECT_REFUSED(env, call)                                                                               \
    do {                                                                                                       \
        long before_ = (env)->errors;                                                                          \
        EXPECT(call, S_ERROR);                                                                                 \
        CHECK((env)->errors > before_, "a refused call logged nothing: " #call);                                \
    } while (0)

static void cycle(long n)
{
    Environment ea = {0, 0}, eb = {0, 0}, ex = {0, 0};
    Instance a, b, x;
    State s = NULL, s2 = NULL, s3 = NULL;
    double u[N_IN], y[N_OUT], y_first[N_OUT], y_replay[N_OUT], t = 0.0, nan_value = NAN, bad;
    unsigned char *buf;
    size_t size = 0;
    const unsigned int unknown = 100000u;
    int k;

    x = instantiate("x", "{not-the-token}", &ex);
    CHECK(x == NULL && ex.errors == 1, "a wrong instantiation token was accepted or not logged");

    a = instantiate("a", INSTANTIATION_TOKEN, &ea);
    b = instantiate("b", INSTANTIATION_TOKEN, &eb);
    if (!a || !b) {
        CHECK(0, "instantiation failed");
        if (a) free_instance(a);
        if (b) free_instance(b);
        return;
    }

    EXPECT_REFUSED(&ea, do_step(a, 0.0, H)); /* not initialized */
    EXPECT_REFUSED(&ea, get_real(a, OUTPUTS, N_OUT, y));
    EXPECT_REFUSED(&ea, set_real(a, INPUTS, 1, &nan_value));
#if defined(NTSMC_CONTROLLER_CONFIG_H)
    EXPECT(set_int(a, FIXED_INT, (int)(n % N_FIXED_INT_VALUES)), S_OK);
    EXPECT(set_int(b, FIXED_INT, (int)((n + 1) % N_FIXED_INT_VALUES)), S_OK);
#else
    {
        const double h_max = H; /* one RK4 step per communication step: valgrind is slow */
        EXPECT(set_real(a, &TUNABLE, 1, &h_max), S_OK);
        EXPECT(set_real(b, &TUNABLE, 1, &h_max), S_OK);
    }
#endif
    EXPECT(enter(a, 0.0), S_OK);
    EXPECT(enter(b, 0.0), S_OK);
    EXPECT(exit_init(a), S_OK);
    EXPECT_REFUSED(&eb, do_step(b, 0.0, H)); /* still initializing */
    EXPECT(exit_init(b), S_OK);

    for (k = 0; k < STEPS; k++) {
        inputs_at(n, k, u);
        EXPECT(set_real(a, INPUTS, N_IN, u), S_OK);
        EXPECT(set_real(b, INPUTS, N_IN, u), S_OK);
        EXPECT(get_real(a, OUTPUTS, N_OUT, y), S_OK);
        CHECK(all_finite(y, N_OUT), "non-finite output");
        EXPECT(do_step(a, t, H), S_OK);
        EXPECT(do_step(b, t, H), S_OK);
        t += H;
    }

    /* state: save, serialize, step, restore the deserialized copy, replay */
    EXPECT(get_state(a, &s), S_OK);
    EXPECT(state_size(a, s, &size), S_OK);
    buf = (unsigned char *)malloc(size + 1);
    if (!buf) {
        CHECK(0, "out of memory");
        return;
    }
    EXPECT(serialize(a, s, buf, size), S_OK);
    EXPECT_REFUSED(&ea, deserialize(a, buf, size - 1, &s2)); /* truncated */
    CHECK(s2 == NULL, "a refused deserialization returned a state");
    buf[0] ^= 0xFF; /* not a state of this FMU */
    EXPECT_REFUSED(&ea, deserialize(a, buf, size, &s2));
    buf[0] ^= 0xFF;
    EXPECT(deserialize(a, buf, size, &s2), S_OK);
    EXPECT(do_step(a, t, H), S_OK);
    EXPECT(get_real(a, OUTPUTS, N_OUT, y_first), S_OK);
    EXPECT(set_state(a, s2), S_OK);
    EXPECT(do_step(a, t, H), S_OK);
    EXPECT(get_real(a, OUTPUTS, N_OUT, y_replay), S_OK);
    CHECK(memcmp(y_first, y_replay, sizeof y_first) == 0, "the replay from a deserialized state differs");
    EXPECT(get_state(a, &s), S_OK); /* overwrite the first state in place */
    EXPECT(free_state(a, &s), S_OK);
    EXPECT(free_state(a, &s2), S_OK);
    CHECK(s == NULL && s2 == NULL, "FreeFMUState left the pointer set");
    EXPECT(free_state(a, &s), S_OK); /* freeing NULL does nothing */
    free(buf);
    t += H;

    /* refused while stepping: an invalid tunable value, an unknown reference, the wrong time */
    bad = -1.0;
    EXPECT_REFUSED(&ea, set_real(a, &TUNABLE, 1, &bad));
    EXPECT_REFUSED(&ea, get_real(a, &unknown, 1, y));
    EXPECT_REFUSED(&ea, do_step(a, t + 1.0, H));
    EXPECT_REFUSED(&ea, do_step(a, t, -H));
    EXPECT(do_step(a, t, H), S_OK);

    EXPECT(terminate(a), S_OK);
    EXPECT_REFUSED(&ea, do_step(a, t + H, H));
    EXPECT(get_real(a, OUTPUTS, N_OUT, y), S_OK);
    CHECK(all_finite(y, N_OUT), "non-finite output after termination");
    EXPECT(reset(a), S_OK);
    EXPECT(enter(a, 1.0), S_OK);
    EXPECT(exit_init(a), S_OK);
    EXPECT(do_step(a, 1.0, H), S_OK);

    /* b kept its own state through all of that */
    EXPECT(get_real(b, OUTPUTS, N_OUT, y), S_OK);
    CHECK(all_finite(y, N_OUT), "non-finite output of the second instance");
    EXPECT(terminate(b), S_OK);

    /* states the master never frees: FreeInstance frees them (valgrind and
     * LeakSanitizer see every block freed) */
    EXPECT(get_state(b, &s), S_OK);
    EXPECT(get_state(b, &s2), S_OK);
    EXPECT(get_state(a, &s3), S_OK);

    free_instance(a);
    free_instance(b);
}

int main(int argc, char **argv)
{
    long cycles = argc > 1 ? strtol(argv[1], NULL, 10) : 10000, n;
    for (n = 0; n < cycles; n++) cycle(n);
    printf("%s FMI %d: %ld cycles, %ld failures\n", MODEL_NAME, FMI_VERSION, cycles, failures);
    return failures == 0 ? 0 : 1;
}

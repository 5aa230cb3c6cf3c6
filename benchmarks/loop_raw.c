/* The raw C closed loop: ntsmc_closed_loop of the C core on the paper scenario
 * (core defaults: Table 1 gains, (49) as printed, reference (50), q(0) of (51)),
 * Ts = 1e-4 s, one RK4 step per sample, into arrays allocated and touched once.
 * Compiled by bench_native.py against the current core and against a baseline
 * core (an earlier commit's ntsmc_core.c), so that both are timed side by side.
 *
 * usage: loop_raw LAW STEPS REPEATS
 * Prints one JSON object: ns per controller step for each repeat, wall clock and
 * CPU time of this process (on a shared machine the CPU time leaves out the time
 * spent waiting for a core), and the final q (to check that both builds compute
 * the same trajectory). One untimed run comes first: the first run of a process
 * pays for the lazy binding of libm, cold caches and branch predictors, and was
 * 10-40 % slower than the ones after it; the figures are those of a loop that
 * runs again and again, as in a campaign. The warm-up is 5,000 steps whatever
 * STEPS (fewer only if STEPS is smaller), so that the difference of two counts
 * of instructions at STEPS >= 5,000 leaves it out. */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ntsmc_core.h"

static double now_ns(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    ntsmc_loop_config c;
    size_t steps, rows;
    double *t, *buf;
    int r, repeats;
    double *wall, *cpu;
    if (argc != 4) {
        fprintf(stderr, "usage: %s LAW STEPS REPEATS\n", argv[0]);
        return 2;
    }
    steps = (size_t)strtoul(argv[2], NULL, 10);
    repeats = atoi(argv[3]);
    rows = steps + 1;
    t = malloc(rows * sizeof *t);
    buf = malloc(7 * NTSMC_N * rows * sizeof *buf);
    wall = malloc((size_t)(repeats > 0 ? repeats : 1) * sizeof *wall);
    cpu = malloc((size_t)(repeats > 0 ? repeats : 1) * sizeof *cpu);
    if (!t || !buf || !wall || !cpu) return 3;
    memset(t, 0, rows * sizeof *t); /* touched once: no page faults inside the timing */
    memset(buf, 0, 7 * NTSMC_N * rows * sizeof *buf);
    ntsmc_law_params_default(&c.law);
    c.law.law = (ntsmc_law)atoi(argv[1]);
    ntsmc_arm_params_default(&c.plant);
    ntsmc_arm_params_default(&c.nominal);
    ntsmc_terms49_default(&c.terms);
    ntsmc_reference_default(&c.ref);
    c.q0[0] = 1.3;
    c.q0[1] = 0.3;
    c.qdot0[0] = c.qdot0[1] = 0.0;
    c.Ts = 1e-4;
    c.n_sub = 1;
    if (ntsmc_closed_loop(&c, steps < 5000 ? steps : 5000, t, buf, buf + NTSMC_N * rows, buf + 2 * NTSMC_N * rows,
                          buf + 3 * NTSMC_N * rows, buf + 4 * NTSMC_N * rows, buf + 5 * NTSMC_N * rows,
                          buf + 6 * NTSMC_N * rows) != 0)
        return 4; /* the untimed warm-up */
    for (r = 0; r < repeats; r++) {
        const size_t R = NTSMC_N * rows;
        const double t0 = now_ns(CLOCK_MONOTONIC), c0 = now_ns(CLOCK_PROCESS_CPUTIME_ID);
        if (ntsmc_closed_loop(&c, steps, t, buf, buf + R, buf + 2 * R, buf + 3 * R, buf + 4 * R, buf + 5 * R,
                              buf + 6 * R) != 0)
            return 4;
        cpu[r] = (now_ns(CLOCK_PROCESS_CPUTIME_ID) - c0) / (double)steps;
        wall[r] = (now_ns(CLOCK_MONOTONIC) - t0) / (double)steps;
    }
    printf("{\"ns_per_step\": [");
    for (r = 0; r < repeats; r++) printf("%s%.2f", r ? ", " : "", wall[r]);
    printf("], \"cpu_ns_per_step\": [");
    for (r = 0; r < repeats; r++) printf("%s%.2f", r ? ", " : "", cpu[r]);
    printf("], \"q_end\": [%.17g, %.17g]}\n", buf[NTSMC_N * steps], buf[NTSMC_N * steps + 1]);
    free(wall);
    free(cpu);
    free(t);
    free(buf);
    return 0;
}

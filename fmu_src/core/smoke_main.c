/* Smoke test of the C core: the paper's scenario (47)-(51), Table 1 gains,
 * Ts = 1e-4 s, 10 s, every law; prints q(10 s). No allocation: the rows live
 * in static storage of this program, not of the core. */
#include "ntsmc_core.h"

#include <math.h>
#include <stdio.h>

#define STEPS 100000

static double t_[STEPS + 1], q_[2 * (STEPS + 1)], qd_[2 * (STEPS + 1)], e_[2 * (STEPS + 1)],
    ed_[2 * (STEPS + 1)], s_[2 * (STEPS + 1)], u_[2 * (STEPS + 1)], z_[2 * (STEPS + 1)];

int main(void)
{
    static const char *names[] = {"st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"};
    ntsmc_loop_config cfg;
    char msg[256];
    int law, bad = 0;
    ntsmc_law_params_default(&cfg.law);
    ntsmc_arm_params_default(&cfg.plant);
    ntsmc_arm_params_default(&cfg.nominal);
    ntsmc_reference_default(&cfg.ref);
    ntsmc_terms49_default(&cfg.terms);
    cfg.q0[0] = 1.3; /* (51) */
    cfg.q0[1] = 0.3;
    cfg.qdot0[0] = 0.0;
    cfg.qdot0[1] = 0.0;
    cfg.Ts = 1e-4;
    cfg.n_sub = 1;
    for (law = 0; law <= 4; law++) {
        const size_t last = 2 * STEPS;
        int rc;
        cfg.law.law = (ntsmc_law)law;
        if (ntsmc_loop_config_check(&cfg, msg, sizeof msg) != 0) {
            fprintf(stderr, "invalid configuration: %s\n", msg);
            return 2;
        }
        rc = ntsmc_closed_loop(&cfg, STEPS, t_, q_, qd_, e_, ed_, s_, u_, z_);
        printf("%-12s t = %.4f  q = (%.12f, %.12f)  e = (%.3e, %.3e)  rc = %d\n", names[law], t_[STEPS],
               q_[last], q_[last + 1], e_[last], e_[last + 1], rc);
        /* every law tracks (50) to well below 0.05 rad after 10 s */
        if (rc != 0 || !(fabs(e_[last]) < 0.05 && fabs(e_[last + 1]) < 0.05)) bad = 1;
    }
    return bad;
}

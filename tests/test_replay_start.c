// SPDX-License-Identifier: MIT
/// A replay whose shift command is at its first sample (the measured format allows any
/// instant of the recording): the command is a time event at the start, taken before the
/// first step. Both SUNDIALS packages refuse a stop time that is not ahead of the current
/// time, so sim.c handles such events without a step; `dctcal diagnose` failed with
/// "tstop = 0 is behind current t = 0" before. Checked for a command at the first sample and
/// a denormal after it, with BDF, Adams and ERK, on a synthetic shift of the default problem.
#include <math.h>
#include <stdlib.h>
#include <unistd.h>

#include "check.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/synth.h"
#include "diagnose/diag_impl.h"
#include "report_text.h"

static void replay_should_start_with_its_command(const char *csv, dct_integrator integrator, double after_first_s)
{
    dct_problem *problem = NULL;
    dct_problem_error pe;
    char err[1024] = "";
    CHECK(dct_problem_load("problems/sedan_dct6.yaml", &problem, &pe) == DCT_OK);
    problem->solver.integrator_fast = integrator;
    dct_model *model = dct_model_create(problem, err, sizeof err);
    dct_measured *m = NULL;
    CHECK(model && dct_measured_load(csv, &m, err, sizeof err) == DCT_OK);
    if (model && m) {
        m->shift_command_s = m->time_s[0] + after_first_s;
        dct_sim_result *r = dct_sim_result_create();
        dct_status st = diag_replay_run(model, m, NULL, DCT_FIDELITY_FAST, NULL, r, err, sizeof err);
        printf("integrator %d, command %g s after the first sample: %s, t_command %.3g s, fill end %.3g s, end %.4g "
               "s %s %s\n",
               (int)integrator, after_first_s, dct_status_name(st), r->t_command_s, r->t_fill_end_s, r->t_end_s, err,
               r->message);
        CHECK(st == DCT_OK);
        CHECK(r->t_command_s >= 0.0 && r->t_command_s <= after_first_s + 1e-12);          // on the replay's clock
        CHECK(r->t_fill_end_s > r->t_command_s);                                          // the shift ran from it
        CHECK(fabs(r->t_end_s - (m->time_s[m->sample_count - 1] - m->time_s[0])) < 1e-9); // the whole recording
        dct_sim_result_destroy(r);
    }
    dct_measured_free(m);
    dct_model_destroy(model);
    dct_problem_free(problem);
}

int main(void)
{
    char dir[] = "/tmp/dctcal_test_replay_XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 2;
    }
    dct_synth_def sd = dct_synth_def_default();
    sd.stage = "early";
    sd.fidelity = DCT_FIDELITY_FAST;
    sd.sample_hz = 1000.0;
    char prefix[128], csv[160], err[1024] = "";
    snprintf(prefix, sizeof prefix, "%s/shift", dir);
    snprintf(csv, sizeof csv, "%s.csv", prefix);
    CHECK(dct_synth_write("problems/sedan_dct6.yaml", &sd, prefix, err, sizeof err) == DCT_OK);
    const dct_integrator kinds[] = {DCT_INTEGRATOR_BDF, DCT_INTEGRATOR_ADAMS, DCT_INTEGRATOR_ERK};
    for (int k = 0; k < 3; ++k) {
        replay_should_start_with_its_command(csv, kinds[k], 0.0);
    }
    replay_should_start_with_its_command(csv, DCT_INTEGRATOR_BDF, 1e-300);
    report_unlink_synth(prefix);
    rmdir(dir);
    return check_report("test_replay_start");
}

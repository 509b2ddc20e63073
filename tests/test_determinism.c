// SPDX-License-Identifier: MIT
/// Determinism: the same problem and inputs give bit-identical traces and metrics, run
/// after run and when two simulations run at once on two threads (hashes compared).
#include <pthread.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "dctcal/metrics.h"
#include "sim_fixture.h"

typedef struct job {
    const dct_model *model;
    const char *stage;
    uint64_t hash;
} job;

/// FNV-1a over the bytes of every trace value and the metrics.
static uint64_t hash_run(const dct_model *model, const char *stage)
{
    dct_run_options opt = dct_run_options_default();
    opt.stage = stage;
    opt.fidelity = DCT_FIDELITY_FULL;
    dct_sim_result *r = dct_sim_result_create();
    uint64_t h = 1469598103934665603ULL;
    if (dct_sim_run(model, &opt, r) == DCT_OK) {
        const unsigned char *p = (const unsigned char *)r->trace->values;
        size_t n = r->trace->row_count * r->trace->column_count * sizeof(double);
        for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ULL;
        dct_metrics m;
        dct_metrics_compute(model, r, &m);
        double v[4] = {m.shift_time_s, m.hub_speed_std_rpm, (double)m.stick_slip_count, m.friction_loss_j};
        p = (const unsigned char *)v;
        for (size_t i = 0; i < sizeof v; ++i) h = (h ^ p[i]) * 1099511628211ULL;
    }
    dct_sim_result_destroy(r);
    return h;
}

static void *run_job(void *arg)
{
    job *j = arg;
    j->hash = hash_run(j->model, j->stage);
    return NULL;
}

int main(void)
{
    fixture f = {0};
    dct_problem_error err;
    if (dct_problem_load("problems/sedan_dct6.yaml", &f.problem, &err) != DCT_OK) return 2;
    f.model = dct_model_create(f.problem, NULL, 0);
    uint64_t a = hash_run(f.model, "final");
    uint64_t b = hash_run(f.model, "final");
    printf("final stage, full fidelity: hash %016llx, again %016llx\n", (unsigned long long)a, (unsigned long long)b);
    CHECK(a == b);
    // Two threads share the model, each owns its simulation.
    job j1 = {f.model, "final", 0}, j2 = {f.model, "early", 0};
    pthread_t t1, t2;
    pthread_create(&t1, NULL, run_job, &j1);
    pthread_create(&t2, NULL, run_job, &j2);
    pthread_join(t1, NULL);
    pthread_join(t2, NULL);
    uint64_t e = hash_run(f.model, "early");
    printf("threads: final %016llx, early %016llx (alone %016llx)\n", (unsigned long long)j1.hash,
           (unsigned long long)j2.hash, (unsigned long long)e);
    CHECK(j1.hash == a);
    CHECK(j2.hash == e);
    CHECK(a != e); // the hash does see the physics
    fixture_free(&f);
    return check_report("test_determinism");
}

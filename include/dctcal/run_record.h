// SPDX-License-Identifier: MIT
/// The record of one simulation run: plain data that the simulator fills and the metrics,
/// tables, calibration and diagnosis read (events, slip episodes, energy ledger, key
/// instants, solver statistics, the trace). It belongs to no part that computes it, so
/// that the metrics depend on the record and not on the integrator (docs/architecture.md).
#ifndef DCTCAL_RUN_RECORD_H
#define DCTCAL_RUN_RECORD_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/status.h"
#include "dctcal/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

/// One discrete event of a run.
typedef struct dct_sim_event {
    double time_s;
    int clutch;      ///< clutch index, or -1 for a controller event
    int mode_before; ///< dct_clutch_mode (model.h, clutch events) or dct_shift_phase (control.h)
    int mode_after;
    double slip_radps; ///< clutch slip at the event (clutch events)
    double torque_nm;  ///< clutch torque just before the event
} dct_sim_event;

/// A slip episode of the on-coming clutch after a break-away (lock -> slip -> lock).
typedef struct dct_slip_episode {
    double start_s;
    double end_s;           ///< NAN if still slipping at the end of the run
    double peak_slip_radps; ///< largest |w_rel| seen in the episode (output grid and events)
} dct_slip_episode;

/// Energy ledger, integrated as CVODES quadratures (J). Balance:
/// source_work = delta_kinetic + delta_potential + damping + friction + road + constraint.
typedef struct dct_energy {
    double source_work_j; ///< engine and torque sources, integral of T*w
    double kinetic_start_j, kinetic_end_j;
    double potential_start_j, potential_end_j; ///< shafts, meshes, bearings
    double damping_j;                          ///< shafts, meshes, bearings
    double friction_j;                         ///< all clutches, integral of tau*w_rel while slipping
    double road_j;                             ///< road load work (rolling, aero, grade)
    double constraint_j;                       ///< work of lock stabilisation (should be ~0)
} dct_energy;

/// Fidelity (docs/model.md): full = all mesh harmonics, TE, bearing DOFs.
typedef enum dct_fidelity {
    DCT_FIDELITY_FULL,
    DCT_FIDELITY_FAST,
    DCT_FIDELITY_COUNT
} dct_fidelity;

/// Everything a run produces. Create with dct_sim_result_create, free with _destroy; the
/// simulator (dct_sim_run) clears and fills it.
typedef struct dct_sim_result {
    dct_status status;
    char message[512]; ///< reason on failure
    dct_trace *trace;  ///< NULL unless record_trace
    dct_sim_event *events;
    size_t event_count, event_capacity;
    dct_slip_episode *episodes; ///< on-coming break-away episodes after its first lock
    size_t episode_count, episode_capacity;
    size_t raw_lock_to_slip; ///< on-coming lock->slip transitions after its first lock
    /* key instants, NAN when they did not happen */
    double t_command_s; ///< shift command
    double t_fill_end_s;
    double t_inertia_start_s;
    double t_handover_s;   ///< coordinated mode: the handover root (T_in - T_on reached 0), else NAN
    double t_engage_s;     ///< coordinated mode: the micro-slip engagement, else NAN
    double t_sync_s;       ///< start of the first stay of the on-coming slip in the sync band that
                           ///< lasted the dwell (docs/metrics.md "Synchronisation"); NAN if none
    double t_first_lock_s; ///< first lock of the on-coming clutch
    double t_end_s;        ///< end of the run (t_sync + post_shift_time, or the limit)
    bool synchronised;
    double end_slip_radps;          ///< mean |w_rel| of the on-coming over the post-shift window
    double micro_slip_threshold_nm; ///< on-coming capacity mu_s*F(p_max)*arm at the end
    double friction_loss_j[8];      ///< per clutch, integral of tau*w_rel from t_command to the end of the
                                    ///< sync dwell (t_sync_confirmed_s), or to t_end when not synchronised
    dct_energy energy;
    /* solver statistics, summed over every integration segment (CVodeReInit zeroes CVODE's own) */
    long steps, rhs_evals, jac_evals, root_events, reinits;
    long root_evals;        ///< root-function evaluations (CVODE's nge)
    long err_test_fails;    ///< local error test failures (netf)
    long nonlin_conv_fails; ///< nonlinear solver convergence failures (ncfn)
    long rhs_calls_seen;    ///< right-hand-side calls the callback itself counted (a check on rhs_evals)
    long root_calls_seen;   ///< root-function calls the callback itself counted (a check on root_evals)
    double wall_time_s;
    double max_mesh_frequency_hz; ///< highest mesh-harmonic frequency reached
    /* effective inputs */
    double rise_rate_bar_per_s, max_pressure_bar;
    double mu_s, k_per_mps, mu_k, alpha_s_per_m; ///< friction parameters used (on-coming lining)
    dct_fidelity fidelity;
    /* friction law and damping of the run (docs/metrics.md) */
    char friction_law[16];  ///< law of the on-coming lining: "linear", "exponential" or "constant"
    double damping_scale;   ///< factor on every damping coefficient (1 = the problem's values)
    double mu_floor_time_s; ///< time any pressed, slipping clutch spent at the floor mu_min (output grid)
    /* synchronisation (docs/metrics.md, "Synchronisation") */
    char sync_reason[384];      ///< why the run did not synchronise; "" when it did or never shifted
    double sync_band_rpm;       ///< the band's upper edge (drive-sense slip), rpm
    double sync_dwell_s;        ///< the stay it needs
    double t_sync_confirmed_s;  ///< t_sync + dwell: friction loss and stick-slip count end here; NAN if none
    double t_slip_end_s;        ///< the controller's end of the inertia phase: first |w_rel| <= lock
                                ///< tolerance or first lock after the command (phase AFTER); NAN if none
    unsigned band_entries;      ///< entries of the slip into the band after the command
    unsigned band_exits;        ///< exits (a reversal included)
    unsigned slip_reversals;    ///< entries of the on-coming into reverse slip (hub faster than drum)
    double t_first_reversal_s;  ///< NAN if none
    double longest_band_stay_s; ///< longest stay in the band before confirmation (s)
} dct_sim_result;

/// A zeroed record; NULL when out of memory.
dct_sim_result *dct_sim_result_create(void);
/// Frees a record and what it holds. Accepts NULL.
void dct_sim_result_destroy(dct_sim_result *result);
/// Frees what a record holds and zeroes it (for reuse by the next run).
void dct_sim_result_clear(dct_sim_result *result);

#ifdef __cplusplus
}
#endif

#endif

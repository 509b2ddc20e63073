// SPDX-License-Identifier: MIT
/// The diagnosis's private parts shared by its modules: a shift's channels, its replay through
/// the model (with the nuisance adjustments that need no recompiled model), the recorder-like
/// filters and the noise estimate (docs/diagnose.md).
#ifndef DCTCAL_DIAG_IMPL_H
#define DCTCAL_DIAG_IMPL_H

#include <stdbool.h>
#include <stddef.h>

#include "dctcal/diagnose.h"

/// Channels of one shift, on the measured time stamps.
typedef struct channels {
    size_t n;
    double *t;
    double *v[DCT_DIAG_CHANNELS];
    double t_command;
    bool synchronised;
} channels;

/// What a replay adjusts without another model: the recorded engine torque's scale, the
/// damping factor and the vehicle-speed sensor's gain (docs/diagnose.md "Nuisance parameters").
typedef struct diag_run_adjust {
    double engine_torque_scale; ///< the replayed torque x this (1 = as recorded)
    double damping_scale;       ///< every damping coefficient x this (NAN = the problem's)
    double vehicle_speed_gain;  ///< the simulated vehicle-speed reading x this (1 = exact)
    const char *stage;          ///< the friction life stage replayed (NULL = the sidecar's)
} diag_run_adjust;

void diag_channels_free(channels *c);
bool diag_channels_alloc(channels *c, size_t n);
/// Borrowed views of a recording's channels (never freed).
void diag_measured_channels(const dct_measured *m, channels *c);
/// Replays m through model with effects fx (NULL = none) and adjustments adj (NULL = none)
/// into r (its trace on the recording's clock from the first sample); err says why it failed.
dct_status diag_replay_run(const dct_model *model, const dct_measured *m, const dct_effects *fx, dct_fidelity fid,
                           const diag_run_adjust *adj, dct_sim_result *r, char *err, size_t err_size);
/// Replays m through model with effects fx (NULL = none) and adjustments adj (NULL = none);
/// the simulated channels are filtered like the recorder and sampled at the measured times.
dct_status diag_simulate_channels(const dct_model *model, const dct_measured *m, const dct_effects *fx,
                                  dct_fidelity fid, const diag_run_adjust *adj, channels *out, char *err,
                                  size_t err_size);
/// Second-order Butterworth low-pass at f0 (causal, from rest).
void diag_lowpass2(const double *x, double *y, size_t n, double fs, double f0);
/// Band b of x (0 shuffle, 1 firing order, 2 high frequency), from its first value.
void diag_band_filter(int b, const double *x_in, double *y, size_t n, double fs);
/// Phase starts of a 1st -> 2nd upshift from its slip speeds (docs/diagnose.md "Where"):
/// [first sample, command, off-going slips (|drum - odd hub| > 40 rpm), on-coming
/// synchronised, last sample]. Synchronised follows the simulator's rule (docs/metrics.md) on
/// recorded speeds: the start of the first stay of |drum - even hub| within band_rpm that lasts
/// dwell_s without a break, or that lasts until the record ends (the record cannot show its
/// break); |slip|, since a locked clutch's recorded slip is noise around zero. Both slips are
/// despiked (a running median of three) and low-passed at 30 Hz first. A judder peak touching
/// the drum speed is no synchronisation.
/// diag_phase_events' findings: the off-going clutch slipped (the handover), the on-coming one
/// stayed in the sync band for the dwell (or until the record ends).
#define DIAG_FOUND_HANDOVER 1u
#define DIAG_FOUND_SYNC     2u
/// The off-going clutch's smoothed slip that marks the handover.
#define DIAG_HANDOVER_SLIP_RPM 40.0
unsigned diag_phase_events(const channels *c, double band_rpm, double dwell_s, double starts[DCT_DIAG_PHASES + 1]);
/// Upper quantile of the chi-square distribution with k degrees of freedom at level alpha
/// (Wilson-Hilferty).
double diag_chi2_upper(unsigned k, double alpha);
/// Noise sigma of channel k, from the second difference before t_command.
double diag_noise_estimate(const channels *m, int k, double t_command);

#endif

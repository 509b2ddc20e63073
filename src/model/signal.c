// SPDX-License-Identifier: MIT
#include "dctcal/signal.h"

#include <math.h>

#include "model/model_impl.h"

double dct_signal_eval(const dct_signal_def *s, double t_s)
{
    switch (s->kind) {
    case DCT_SIGNAL_SINE:
        if (t_s < s->start_time_s) {
            return s->offset;
        }
        return s->offset + s->amplitude * sin(2.0 * DCT_PI * s->frequency_hz * (t_s - s->start_time_s) + s->phase_rad);
    case DCT_SIGNAL_STEP:
        return t_s < s->start_time_s ? s->offset : s->offset + s->amplitude;
    case DCT_SIGNAL_CONSTANT:
    case DCT_SIGNAL_COUNT:
        break;
    }
    return s->offset;
}

double dct_engine_map_torque(const dct_engine_def *e, double throttle, double speed_rpm)
{
    size_t rows = e->map_count;
    double thr = throttle;
    dct_interp1_point at = dct_interp1_locate(e->speed_axis_rpm, e->speed_axis_count, speed_rpm);
    if (thr <= e->map[0].throttle) {
        return dct_interp1_on(e->map[0].torque_nm, at);
    }
    if (thr >= e->map[rows - 1].throttle) {
        return dct_interp1_on(e->map[rows - 1].torque_nm, at);
    }
    size_t i = 0;
    while (i + 2 < rows && e->map[i + 1].throttle <= thr) {
        ++i;
    }
    double t0 = dct_interp1_on(e->map[i].torque_nm, at);
    double t1 = dct_interp1_on(e->map[i + 1].torque_nm, at);
    double w = (thr - e->map[i].throttle) / (e->map[i + 1].throttle - e->map[i].throttle);
    return t0 + w * (t1 - t0);
}

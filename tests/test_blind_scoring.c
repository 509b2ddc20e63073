// SPDX-License-Identifier: MIT
// How the blind check scores a verdict (docs/blindtest.md "Scores"): by the issue's effect
// families (dct_effect_family), so a verdict that names another effect of the truth's family
// (the on-coming kiss offset as the kiss offset) is right, and one of another family is wrong
// whatever its parameters; the indistinguishable class, two-effect truths, none and the effect
// outside the library.
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "dctcal/blindtest.h"
#include "dctcal/effects.h"

static dct_blind_case make_case(const char *truth, const char *truth_class, const char *verdict, const char *same)
{
    dct_blind_case c;
    memset(&c, 0, sizeof c);
    snprintf(c.truth, sizeof c.truth, "%s", truth);
    snprintf(c.truth_class, sizeof c.truth_class, "%s", truth_class);
    snprintf(c.verdict, sizeof c.verdict, "%s", verdict);
    snprintf(c.same_class, sizeof c.same_class, "%s", same);
    return c;
}

static bool correct(const char *truth, const char *truth_class, const char *verdict, const char *same)
{
    dct_blind_case c = make_case(truth, truth_class, verdict, same);
    return dct_blind_verdict_correct(&c);
}

/// Every library effect has a family; the families the issue lists group exactly the effects
/// that act through the same part (the actuator's two, the two kiss points) and no others.
static void families_should_follow_the_issue(void)
{
    for (size_t i = 0; i < dct_effect_count(); ++i) {
        const dct_effect_info *e = dct_effect_at(i);
        CHECK(e->family != NULL && e->family[0] != '\0');
        CHECK(strcmp(dct_effect_family(e->name), e->family) == 0);
        for (size_t j = 0; j < i; ++j) {
            const dct_effect_info *o = dct_effect_at(j);
            bool pair = (strstr(e->name, "kiss") && strstr(o->name, "kiss")) ||
                        (strcmp(e->name, "pressure_overshoot") == 0 && strcmp(o->name, "hydraulic_lag") == 0);
            if (pair != (strcmp(e->family, o->family) == 0)) {
                fprintf(stderr, "families of %s (%s) and %s (%s)\n", e->name, e->family, o->name, o->family);
            }
            CHECK(pair == (strcmp(e->family, o->family) == 0));
        }
    }
    CHECK(strcmp(dct_effect_family("sensor_delay"), dct_effect_family("sensor_offset")) == 0);
    CHECK(strcmp(dct_effect_family("none"), "none") == 0);
    CHECK(strcmp(dct_effect_family("unknown"), "unknown") == 0);
}

static void verdicts_should_be_scored_by_family(void)
{
    // Same family, another member: right (the foreign blind check's case 2).
    CHECK(correct("oncoming_kiss_offset", "oncoming_kiss_offset", "kiss_offset", ""));
    CHECK(correct("hydraulic_lag", "hydraulic_lag", "pressure_overshoot", ""));
    // Another family: wrong, also when the truth's name is a prefix of the verdict's.
    CHECK(!correct("gear_backlash", "gear_backlash", "pressure_overshoot", ""));
    CHECK(!correct("thermal_friction", "thermal_friction", "none", ""));
    CHECK(!correct("kiss_offset", "kiss_offset", "unknown", ""));
    // The verdict's indistinguishable class holds the truth's family: right.
    CHECK(correct("gear_backlash", "gear_backlash", "pressure_overshoot", "hydraulic_lag, gear_backlash"));
    CHECK(correct("oncoming_kiss_offset", "oncoming_kiss_offset", "clutch_drag", "kiss_offset"));
    CHECK(!correct("gear_backlash", "gear_backlash", "pressure_overshoot", "hydraulic_lag, clutch_drag"));
    // Two effects: one of them (by family) is enough.
    CHECK(correct("gear_backlash+hydraulic_lag", "two effects", "pressure_overshoot", ""));
    CHECK(correct("gear_backlash+hydraulic_lag", "two effects", "gear_backlash", ""));
    CHECK(!correct("gear_backlash+hydraulic_lag", "two effects", "clutch_drag", ""));
    CHECK(!correct("gear_backlash+hydraulic_lag", "two effects", "none", ""));
    // none and the effect outside the library.
    CHECK(correct("none", "none", "none", ""));
    CHECK(!correct("none", "none", "unknown", ""));
    CHECK(!correct("none", "none", "clutch_drag", ""));
    CHECK(correct("damper_two_stage", "outside library", "unknown", ""));
    CHECK(!correct("damper_two_stage", "outside library", "none", ""));
    CHECK(!correct("damper_two_stage", "outside library", "damper_two_stage", ""));
}

int main(void)
{
    families_should_follow_the_issue();
    verdicts_should_be_scored_by_family();
    return check_report("test_blind_scoring");
}

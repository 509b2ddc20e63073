// SPDX-License-Identifier: MIT
/// Private to the diagnosis part: a foreign plant variant as the "plant" object of synth's
/// truth file (docs/blindtest.md).
#ifndef DCTCAL_DIAGNOSE_VARIANT_JSON_H
#define DCTCAL_DIAGNOSE_VARIANT_JSON_H

#include "base/json.h"
#include "dctcal/variant.h"

/// {"mode": "foreign", "variant_seed": K, every drawn value, keyed by element name}; NULL
/// when memory runs out. p is the nominal problem the variant was drawn for.
json_t *dct_plant_variant_json(const dct_plant_variant *v, const dct_problem *p);

#endif

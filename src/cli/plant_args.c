// SPDX-License-Identifier: MIT
/// --plant own|foreign and --variant-seed K of synth and blindtest (docs/blindtest.md).
#include <limits.h>

#include "cli/cli.h"

bool cli_plant(const cli_args *a, dct_plant_mode *mode, uint64_t *variant_seed)
{
    const char *name = cli_get(a, "plant");
    *mode = name ? dct_plant_mode_parse(name) : DCT_PLANT_OWN;
    if (*mode == DCT_PLANT_MODE_COUNT) {
        cli_error("dctcal %s: --plant '%s': expected own or foreign\n", a->command, cli_shown(name));
        return false;
    }
    if (*mode == DCT_PLANT_FOREIGN && cli_get(a, "perturb")) {
        // The variant's own parameter errors (up to 20 %) replace the perturbation.
        cli_error("dctcal %s: --perturb: not with --plant foreign (the variant draws its own parameter errors)\n",
                  a->command);
        return false;
    }
    if (!variant_seed) return true;
    long long seed = 1;
    if (!cli_long(a, "variant-seed", 0, LLONG_MAX, &seed)) return false;
    if (cli_get(a, "variant-seed") && *mode != DCT_PLANT_FOREIGN) {
        cli_error("dctcal %s: --variant-seed: only with --plant foreign\n", a->command);
        return false;
    }
    *variant_seed = (uint64_t)seed;
    return true;
}

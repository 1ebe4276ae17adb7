/* cb_fault_table: the compiled fault-kind table (cb_fault_plan.c) as JSON, for the test that
 * the Python schema (tools/hil/faults.py) reads the same table.
 *   cb_fault_table              the table
 *   cb_fault_table --check F    parse scenario file F: "ok N" or "error: <message>" (exit 1) */
#include <stdio.h>
#include <string.h>

#include "port/hil/cb_fault_plan.h"

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--check") == 0) {
        static cb_fault_plan_t plan;
        char err[256] = "";
        if (cb_fault_plan_load(&plan, argv[2], err, sizeof err) != CB_OK) {
            printf("error: %s\n", err);
            return 1;
        }
        printf("ok %d\n", plan.n);
        return 0;
    }
    static const char *const tgt[] = {"null", "\"bus\"", "\"joint\"", "\"axis\""};
    printf("{");
    for (int k = 1; k < CB_FAULT_N_KINDS; ++k) {
        const cb_fault_kind_info_t *ki = cb_fault_kind_info((cb_fault_kind_t)k);
        printf("%s\"%s\": {\"layer\": \"%s\", \"target\": %s, \"params\": [", k > 1 ? ", " : "",
               ki->name, cb_fault_layer_name(ki->layer), tgt[ki->target]);
        for (int p = 0; p < ki->n_params; ++p) {
            printf("%s[\"%s\", %.17g, %.17g, %.17g]", p ? ", " : "", ki->param[p], ki->def[p],
                   ki->lo[p], ki->hi[p]);
        }
        printf("]}");
    }
    printf("}\n");
    return 0;
}

/**
 * @file fuzz_fault_plan.c
 * @brief libFuzzer: cb_fault_plan_parse (firmware/port/hil/cb_fault_plan.c), a scenario's
 *        `faults` list, over any text. Properties: a failed parse leaves the plan untouched
 *        and says why; a parsed plan has at most CB_FAULT_MAX faults, each of a known kind,
 *        a target valid for its kind, parameters inside the kind's [lo, hi], t0 <= t1; it is
 *        found active at its start; its random draws are in [0, 1).
 */
#include "fuzz_common.h"
#include "port/hil/cb_fault_plan.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static cb_fault_plan_t plan, ref;
    char *text = malloc(size + 1);
    memcpy(text, data, size);
    text[size] = '\0';
    char err[256];
    memset(err, 'x', sizeof err);
    memset(&plan, 0x77, sizeof plan);
    memcpy(&ref, &plan, sizeof ref);
    const cb_status_t st = cb_fault_plan_parse(&plan, text, err, (int)sizeof err);
    free(text);
    if (st != CB_OK) {
        FUZZ_CHECK(st == CB_ERR_ARG || st == CB_ERR_RANGE, "status %d", st);
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0', "error message");
        FUZZ_CHECK(memcmp(&plan, &ref, sizeof plan) == 0, "failed parse wrote the plan");
        return 0;
    }
    FUZZ_CHECK(plan.n >= 0 && plan.n <= CB_FAULT_MAX, "n = %d", plan.n);
    for (int i = 0; i < plan.n; ++i) {
        const cb_fault_t *f = &plan.f[i];
        const cb_fault_kind_info_t *ki = cb_fault_kind_info(f->kind);
        FUZZ_CHECK(ki != NULL && cb_fault_kind_by_name(ki->name) == f->kind, "fault %d kind", i);
        const int ntarget = ki->target == CB_FAULT_TARGET_BUS     ? CB_CAN_N_BUSES
                            : ki->target == CB_FAULT_TARGET_JOINT ? CB_N_JOINTS
                            : ki->target == CB_FAULT_TARGET_AXIS  ? 3
                                                                  : 0;
        FUZZ_CHECK(ntarget == 0 ? f->target == -1 : (f->target >= 0 && f->target < ntarget),
                   "fault %d (%s) target %d", i, ki->name, f->target);
        for (int p = 0; p < ki->n_params; ++p) {
            FUZZ_CHECK(isfinite(f->p[p]) && f->p[p] >= ki->lo[p] && f->p[p] <= ki->hi[p],
                       "fault %d (%s) %s = %g", i, ki->name, ki->param[p], f->p[p]);
        }
        FUZZ_CHECK(f->t0_us >= 0 && f->t0_us <= f->t1_us, "fault %d times", i);
        FUZZ_CHECK(cb_fault_active(&plan, f->kind, f->target, f->t0_us) != NULL,
                   "fault %d not active at its start", i);
        for (uint64_t k = 0; k < 4; ++k) {
            const double u = cb_fault_rand(f, k * 0x9E3779B97F4A7C15ull);
            FUZZ_CHECK(u >= 0.0 && u < 1.0, "draw %g", u);
        }
        (void)cb_fault_plan_has_layer(&plan, ki->layer);
        (void)cb_fault_layer_name(ki->layer);
    }
    return 0;
}

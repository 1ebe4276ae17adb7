/* The compiled parameter tables as JSON (issue 23 item 6): the defaults the real
 * *_config_default() / cmd_limits_default() functions produce, named by the rows of the .def
 * tables, and the verdict of posbal_init() / jctl_init() at each row's range ends and just
 * outside them. With a scenario path: also posbal_app_from_scenario()'s verdict and message on
 * it. tests/tools/test_params.py compares this with cbtools.params's reading of the same rows
 * and with cbtools.hil.scenario's verdict. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cb_model.h"
#include "command/cmd_sm.h"
#include "joint/jctl.h"
#include "operator/posbal_app.h"
#include "port/hil/cb_scenario.h"
#include "wbc/posbal.h"
#include "wbc/wbc.h"
#include "wbc/wbc_comest.h"

static const char *s_sep;

static void key(const char *k)
{
    printf("%s\"%s\": ", s_sep, k);
    s_sep = ", ";
}

static int posbal_ok(const posbal_config_t *c)
{
    posbal_t pb;
    return posbal_init(&pb, c) == CB_OK;
}

static void dump_posbal(void)
{
    posbal_config_t d, c;
    posbal_config_default(&d);
    printf("\"posbal\": {\"defaults\": {");
    s_sep = "";
#define POSBAL_PARAM(field, def, lo, hi, unit, scen, note)                                         \
    key(#field);                                                                                   \
    printf("%.17g", d.field);
#include "wbc/posbal_params.def"
#undef POSBAL_PARAM
    /* [lo ok, hi ok, below lo rejected, above hi rejected, NaN rejected] */
    printf("}, \"range\": {");
    s_sep = "";
#define POSBAL_PARAM(field, def, lo, hi, unit, scen, note)                                         \
    key(#field);                                                                                   \
    c = d, c.field = (lo);                                                                         \
    printf("[%d, ", posbal_ok(&c));                                                                \
    c = d, c.field = (hi);                                                                         \
    printf("%d, ", posbal_ok(&c));                                                                 \
    c = d, c.field = nextafter((lo), -INFINITY);                                                   \
    printf("%d, ", !posbal_ok(&c));                                                                \
    c = d, c.field = nextafter((hi), INFINITY);                                                    \
    printf("%d, ", !posbal_ok(&c));                                                                \
    c = d, c.field = NAN;                                                                          \
    printf("%d]", !posbal_ok(&c));
#include "wbc/posbal_params.def"
#undef POSBAL_PARAM
    printf("}}");
}

static void dump_wbc(void)
{
    static wbc_config_t d;
    wbc_config_default(&d);
    printf("\"wbc\": {\"defaults\": {");
    s_sep = "";
#define WBC_PARAM(field, def, unit, note)                                                          \
    key(#field);                                                                                   \
    printf("%.17g", (double)d.field);
#include "wbc/wbc_params.def"
#undef WBC_PARAM
#undef WBC_CLASS_DAMPING
    printf("}, \"damping\": {");
    s_sep = "";
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        static const char *names[] = {"LEG", "TORSO", "ARM", "NECK"};
        printf("%s\"%s\": [\"%s\", %.17g]", s_sep, cb_joints[j].name, names[cb_joints[j].cls],
               d.damping_Nm_s_rad[j]);
        s_sep = ", ";
    }
    printf("}}");
}

static int jctl_ok(int j, const jctl_config_t *c)
{
    static jctl_t jc;
    return jctl_init(&jc, j, c) == CB_OK;
}

static void dump_jctl(void)
{
    printf("\"jctl\": {\"by_class\": {");
    const char *csep = "";
    for (int cls = 0; cls < 4; ++cls) {
        int j = 0;
        while (j < CB_N_JOINTS && cb_joint_hw[j].actuator_class != cls) {
            ++j;
        }
        if (j == CB_N_JOINTS) {
            continue;
        }
        jctl_config_t d, c;
        (void)jctl_config_default(&d, j);
        printf("%s\"%d\": {\"joint\": \"%s\", \"defaults\": {", csep, cls, cb_joints[j].name);
        csep = ", ";
        s_sep = "";
#define JCTL_PARAM(field, def, lo, hi, unit, note)                                                 \
    key(#field);                                                                                   \
    printf("%.9g", (double)d.field);
#define JCTL_PARAM_DERIVED(field, lo, hi, unit, note)                                              \
    key(#field);                                                                                   \
    printf("%.9g", (double)d.field);
#include "joint/jctl_params.def"
#undef JCTL_PARAM
#undef JCTL_PARAM_DERIVED
#undef JCTL_CLASS_GAINS
        printf("}, \"range\": {");
        s_sep = "";
#define JCTL_RANGE(field, lo, hi)                                                                  \
    key(#field);                                                                                   \
    c = d, c.field = (lo);                                                                         \
    printf("[%d, ", jctl_ok(j, &c));                                                               \
    c = d, c.field = (hi);                                                                         \
    printf("%d, ", jctl_ok(j, &c));                                                                \
    c = d, c.field = nextafterf((lo), -INFINITY);                                                  \
    printf("%d, ", !jctl_ok(j, &c));                                                               \
    c = d, c.field = nextafterf((hi), INFINITY);                                                   \
    printf("%d, ", !jctl_ok(j, &c));                                                               \
    c = d, c.field = NAN;                                                                          \
    printf("%d]", !jctl_ok(j, &c));
#define JCTL_PARAM(field, def, lo, hi, unit, note) JCTL_RANGE(field, lo, hi)
#define JCTL_PARAM_DERIVED(field, lo, hi, unit, note) JCTL_RANGE(field, lo, hi)
#include "joint/jctl_params.def"
#undef JCTL_PARAM
#undef JCTL_PARAM_DERIVED
#undef JCTL_CLASS_GAINS
        printf("}}");
    }
    printf("}}");
}

/* wbc_comest_config_valid() at lo and hi and one ulp either side of each */
static void dump_comest(void)
{
    wbc_comest_config_t d, c;
    wbc_comest_config_default(&d);
    printf("\"comest\": {\"defaults\": {");
    s_sep = "";
#define COMEST_PARAM(field, def, lo, hi, lo_open, hi_open, unit, note)                             \
    key(#field);                                                                                   \
    printf("%.17g", d.field);
#include "wbc/wbc_comest_params.def"
#undef COMEST_PARAM
    printf("}, \"valid\": {");
    s_sep = "";
#define COMEST_AT(field, x)                                                                        \
    c = d, c.field = (x);                                                                          \
    printf("%d", wbc_comest_config_valid(&c));
#define COMEST_PARAM(field, def, lo, hi, lo_open, hi_open, unit, note)                             \
    key(#field);                                                                                   \
    printf("[");                                                                                   \
    COMEST_AT(field, nextafter((lo), -INFINITY)) printf(", ");                                     \
    COMEST_AT(field, (lo)) printf(", ");                                                           \
    COMEST_AT(field, nextafter((lo), INFINITY)) printf(", ");                                      \
    COMEST_AT(field, nextafter((hi), -INFINITY)) printf(", ");                                     \
    COMEST_AT(field, (hi)) printf(", ");                                                           \
    COMEST_AT(field, nextafter((hi), INFINITY)) printf("]");
#include "wbc/wbc_comest_params.def"
#undef COMEST_PARAM
#undef COMEST_AT
    printf("}}");
}

static void dump_cmd_limits(void)
{
    cmd_limits_t d;
    cmd_limits_default(&d);
    printf("\"cmd_limits\": {\"defaults\": {");
    s_sep = "";
#define CMD_LIMIT(field, def, unit, note)                                                          \
    key(#field);                                                                                   \
    printf("%.17g", (double)d.field);
#include "command/cmd_limits.def"
#undef CMD_LIMIT
    printf("}}");
}

int main(int argc, char **argv)
{
    printf("{");
    dump_posbal();
    printf(", ");
    dump_wbc();
    printf(", ");
    dump_jctl();
    printf(", ");
    dump_cmd_limits();
    printf(", ");
    dump_comest();
    if (argc > 1) {
        char err[256] = "";
        cb_scenario_t sc;
        cb_status_t st = cb_scenario_open(&sc, argv[1], err, sizeof err);
        if (st == CB_OK) {
            int on = 0;
            posbal_config_t cfg;
            st = posbal_app_from_scenario(&sc, &on, &cfg, err, sizeof err);
            cb_scenario_close(&sc);
        }
        printf(", \"scenario\": {\"ok\": %d, \"err\": \"", st == CB_OK);
        for (const char *p = err; *p; ++p) {
            if (*p != '"' && *p != '\\') {
                putchar(*p);
            }
        }
        printf("\"}");
    }
    printf("}\n");
    return 0;
}

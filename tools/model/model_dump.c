/* Prints the generated firmware model tables, and quantities recomputed from them in C,
 * as one JSON object. tests/model/test_model_pinocchio.py compares it with Pinocchio. */
#include <stdio.h>

#include "cb_model.h"

static void vec(const char *key, const double *v, int n, const char *end)
{
    printf("\"%s\": [", key);
    for (int i = 0; i < n; ++i) {
        printf("%.17g%s", v[i], i + 1 < n ? ", " : "");
    }
    printf("]%s", end);
}

int main(void)
{
    /* zero posture: link frames are parallel to the base, so positions just add up */
    double pos[CB_N_LINKS][3] = {{0.0, 0.0, 0.0}};
    double m = 0.0, c[3] = {0.0, 0.0, 0.0};
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_joint_desc_t *jd = &cb_joints[j];
        for (int k = 0; k < 3; ++k) {
            pos[jd->child_link][k] = pos[jd->parent_link][k] + jd->origin_m[k];
        }
    }
    for (int i = 0; i < CB_N_LINKS; ++i) {
        m += cb_links[i].mass_kg;
        for (int k = 0; k < 3; ++k) {
            c[k] += cb_links[i].mass_kg * (pos[i][k] + cb_links[i].com_m[k]);
        }
    }
    for (int k = 0; k < 3; ++k) {
        c[k] /= m;
    }
    const double zc[3] = {CB_ZERO_COM_X_M, CB_ZERO_COM_Y_M, CB_ZERO_COM_Z_M};
    printf("{\"total_mass_kg\": %.17g, \"mass_sum_c_kg\": %.17g, ", CB_TOTAL_MASS_KG, m);
    vec("zero_com_m", zc, 3, ", ");
    vec("zero_com_c_m", c, 3, ", ");
    printf("\"zero_base_height_m\": %.17g, \"joints\": [", CB_ZERO_BASE_HEIGHT_M);
    for (int j = 0; j < CB_N_JOINTS; ++j) {
        const cb_joint_desc_t *jd = &cb_joints[j];
        printf("{\"name\": \"%s\", \"parent\": \"%s\", \"child\": \"%s\", \"lower\": %.17g, "
               "\"upper\": %.17g, ",
               jd->name, cb_links[jd->parent_link].name, cb_links[jd->child_link].name,
               jd->lower_rad, jd->upper_rad);
        vec("axis", jd->axis, 3, ", ");
        vec("origin", jd->origin_m, 3, "}");
        printf("%s", j + 1 < CB_N_JOINTS ? ", " : "], \"links\": [");
    }
    for (int i = 0; i < CB_N_LINKS; ++i) {
        printf("{\"name\": \"%s\", \"mass\": %.17g, ", cb_links[i].name, cb_links[i].mass_kg);
        vec("com", cb_links[i].com_m, 3, ", ");
        vec("inertia", cb_links[i].inertia_kgm2, 6, "}");
        printf("%s", i + 1 < CB_N_LINKS ? ", " : "], \"contacts\": [");
    }
    for (int i = 0; i < CB_N_CONTACTS; ++i) {
        printf("{\"name\": \"%s\", \"link\": \"%s\", ", cb_contacts[i].name,
               cb_links[cb_contacts[i].link].name);
        vec("pos", cb_contacts[i].pos_m, 3, "}");
        printf("%s", i + 1 < CB_N_CONTACTS ? ", " : "]}\n");
    }
    return 0;
}

/* Record of the wbc_step golden run (tests/mcu/wbc_replay.c, wgolden_cmp.c): per tick
 * WG_REC_DOUBLES little-endian doubles then WG_REC_INTS int32s, after a 16-byte header. */
#ifndef WGOLDEN_H
#define WGOLDEN_H

#include <stdint.h>
#include <string.h>

#include "port/mcu/cm_hostio.h"
#include "wbc/wbc.h"

#define WG_MAGIC "CBWGOLD1-------"
#define WG_TICKS 3000
/* tau 34, f_u 3, f_P 3, zmp 3, cop 3, T_z 1, com 3, com_vel 3, f_S 8x3, f_F 2x3,
 * base_moment 3, quat 4, bias 3, rpy 3, world_yaw 1, origin 3 */
#define WG_REC_DOUBLES                                                                             \
    (CB_N_JOINTS + 3 * 4 + 1 + 3 * 2 + 3 * CB_N_CONTACTS + 6 + 3 + 4 + 3 + 3 + 1 + 3)
#define WG_REC_INTS 4 /* status, flags, mode, n_contacts_active */
#define WG_REC_LEN (8 * WG_REC_DOUBLES + 4 * WG_REC_INTS)

/* field groups for the per-field report: name, number of doubles */
static const struct {
    const char *name;
    int n;
} wg_groups[] = {{"tau_Nm", CB_N_JOINTS},
                 {"f_u_N", 3},
                 {"f_P_N", 3},
                 {"zmp_w_m", 3},
                 {"cop_w_m", 3},
                 {"T_z_Nm", 1},
                 {"com_w_m", 3},
                 {"com_vel", 3},
                 {"f_S_N", 3 * CB_N_CONTACTS},
                 {"f_F_N", 6},
                 {"base_moment", 3},
                 {"quat_wb", 4},
                 {"gyro_bias", 3},
                 {"base_rpy", 3},
                 {"world_yaw", 1},
                 {"origin_est", 3}};
#define WG_N_GROUPS ((int)(sizeof wg_groups / sizeof wg_groups[0]))

static inline void wg_pack(const wbc_output_t *o, uint8_t *p)
{
    double d[WG_REC_DOUBLES];
    int n = 0;
#define WG_ADD(arr, cnt)                                                                           \
    do {                                                                                           \
        memcpy(d + n, (arr), sizeof(double) * (cnt));                                              \
        n += (cnt);                                                                                \
    } while (0)
    WG_ADD(o->tau_Nm, CB_N_JOINTS);
    WG_ADD(o->f_u_N, 3);
    WG_ADD(o->f_P_N, 3);
    WG_ADD(o->zmp_w_m, 3);
    WG_ADD(o->cop_w_m, 3);
    WG_ADD(&o->T_z_Nm, 1);
    WG_ADD(o->com_w_m, 3);
    WG_ADD(o->com_vel_w_m_s, 3);
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        WG_ADD(o->f_S_N[k], 3);
    }
    WG_ADD(o->f_F_N[0], 3);
    WG_ADD(o->f_F_N[1], 3);
    WG_ADD(o->base_moment_Nm, 3);
    WG_ADD(o->quat_wb, 4);
    WG_ADD(o->gyro_bias_rad_s, 3);
    WG_ADD(o->base_rpy_w_rad, 3);
    WG_ADD(&o->world_yaw_rad, 1);
    WG_ADD(o->origin_est_m, 3);
#undef WG_ADD
    memcpy(p, d, sizeof d);
    const int32_t iv[WG_REC_INTS] = {(int32_t)o->status, (int32_t)o->flags, (int32_t)o->mode,
                                     (int32_t)o->n_contacts_active};
    memcpy(p + sizeof d, iv, sizeof iv);
}

static inline void wg_put_kv(const char *key, int64_t v)
{
    char buf[96];
    size_t n = strlen(key);
    memcpy(buf, key, n);
    buf[n++] = ' ';
    char dig[21];
    int k = 0;
    uint64_t u = v < 0 ? 0u : (uint64_t)v;
    do {
        dig[k++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u);
    while (k) {
        buf[n++] = dig[--k];
    }
    buf[n++] = '\n';
    buf[n] = 0;
    cm_io_puts(buf);
}

#endif /* WGOLDEN_H */

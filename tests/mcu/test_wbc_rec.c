/* The WBC golden-vector recording (docs/mcu.md): the record format of
 * firmware/replay/cm_wbc_replay.h and the recorder firmware/telemetry/cb_rawrec.h.
 *  - every byte of wbc_input_t / wbc_config_t outside struct padding survives pack + unpack
 *    (a field missing from the packer leaves its bytes zero: the count of differing bytes
 *    then exceeds the padding, sizeof minus the packed length);
 *  - the output record puts each named field group where the comparator looks for it;
 *  - the header rejects another format;
 *  - the recorder keeps order and content across a concurrent writer, splits records into
 *    the two files, and when the writer is stuck (a FIFO nobody reads) the loop side is
 *    refused a slot after the ring is full (never blocks), and the drop is counted. */
#define _GNU_SOURCE
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cb_status.h"
#include "cb_test.h"
#include "telemetry/cb_rawrec.h"
#include "replay/cm_wbc_replay.h"

static uint32_t s_lcg = 12345u;
static uint8_t rnd_nonzero(void)
{
    s_lcg = s_lcg * 1103515245u + 12345u;
    return (uint8_t)(1u + (s_lcg >> 16) % 255u);
}
static void fill_nonzero(void *p, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        ((uint8_t *)p)[i] = rnd_nonzero();
    }
}
static size_t bytes_differ(const void *a, const void *b, size_t n)
{
    size_t d = 0;
    for (size_t i = 0; i < n; ++i) {
        d += ((const uint8_t *)a)[i] != ((const uint8_t *)b)[i];
    }
    return d;
}

static wbc_input_t s_in, s_in2;
static wbc_config_t s_cfg, s_cfg2;
static uint8_t s_buf[8192], s_buf2[8192];

static void test_input_record_carries_every_field(void **st)
{
    (void)st;
    for (int trial = 0; trial < 20; ++trial) {
        fill_nonzero(&s_in, sizeof s_in);
        s_in.cmd.mode = (wbc_mode_t)(trial % 4);
        memset(&s_in2, 0, sizeof s_in2);
        const cm_wbc_tick_t t = {(uint32_t)trial, 7 * trial, 3, 2, CM_WBC_TICK_LATE};
        assert_int_equal(cm_wbc_pack_tick(&t, &s_in, s_buf), CM_WBC_IN_REC_LEN);
        cm_wbc_tick_t t2;
        assert_int_equal(cm_wbc_unpack_tick(s_buf, &t2, &s_in2), CM_WBC_IN_REC_LEN);
        assert_int_equal(bytes_differ(&s_in, &s_in2, sizeof s_in),
                         sizeof(wbc_input_t) - CM_WBC_INPUT_LEN);
        assert_int_equal(t2.seq, t.seq);
        assert_int_equal(t2.lockstep_tick, t.lockstep_tick);
        assert_int_equal(t2.app_mode, 3);
        assert_int_equal(t2.cmds_accepted, 2);
        assert_int_equal(t2.flags, CM_WBC_TICK_LATE);
        assert_int_equal(s_in2.cmd.mode, s_in.cmd.mode);
        /* spot checks of the layout: the time first, then ... the posture reference, the
         * measured torques and their valid flags last (issue 26) */
        assert_memory_equal(s_buf + CM_WBC_TICK_HDR_LEN, &s_in.t_us, 8);
        assert_memory_equal(s_buf + CM_WBC_IN_REC_LEN - 17 * CB_N_JOINTS, s_in.cmd.q_ref_rad,
                            8 * CB_N_JOINTS);
        assert_memory_equal(s_buf + CM_WBC_IN_REC_LEN - 9 * CB_N_JOINTS, s_in.tau_meas_Nm,
                            8 * CB_N_JOINTS);
        assert_memory_equal(s_buf + CM_WBC_IN_REC_LEN - CB_N_JOINTS, s_in.tau_meas_valid,
                            CB_N_JOINTS);
        /* pack(unpack(pack(x))) == pack(x) */
        assert_int_equal(cm_wbc_pack_tick(&t2, &s_in2, s_buf2), CM_WBC_IN_REC_LEN);
        assert_memory_equal(s_buf, s_buf2, CM_WBC_IN_REC_LEN);
    }
}

static void test_config_header_carries_every_field(void **st)
{
    (void)st;
    fill_nonzero(&s_cfg, sizeof s_cfg);
    memset(&s_cfg2, 0, sizeof s_cfg2);
    assert_int_equal(cm_wbc_pack_in_hdr(&s_cfg, s_buf), 0);
    assert_int_equal(cm_wbc_unpack_in_hdr(s_buf, &s_cfg2), 0);
    assert_int_equal(bytes_differ(&s_cfg, &s_cfg2, sizeof s_cfg),
                     sizeof(wbc_config_t) - CM_WBC_CFG_LEN);
    /* the real default config round-trips to a config wbc_init accepts, bit for bit */
    static wbc_t w;
    wbc_config_default(&s_cfg);
    memset(&s_cfg2, 0, sizeof s_cfg2);
    assert_int_equal(cm_wbc_pack_in_hdr(&s_cfg, s_buf), 0);
    assert_int_equal(cm_wbc_unpack_in_hdr(s_buf, &s_cfg2), 0);
    assert_int_equal(wbc_init(&w, &s_cfg2), CB_OK);
    assert_int_equal(cm_wbc_pack_in_hdr(&s_cfg2, s_buf2), 0);
    assert_memory_equal(s_buf, s_buf2, CM_WBC_IN_HDR_LEN);
    /* another format is refused */
    s_buf[3] ^= 1u;
    assert_int_equal(cm_wbc_unpack_in_hdr(s_buf, &s_cfg2), -1);
    s_buf[3] ^= 1u;
    const uint32_t bad_len = CM_WBC_IN_REC_LEN + 8;
    memcpy(s_buf + 12, &bad_len, 4);
    assert_int_equal(cm_wbc_unpack_in_hdr(s_buf, &s_cfg2), -1);
}

static void test_output_groups_match_the_struct(void **st)
{
    (void)st;
    static wbc_output_t o;
    memset(&o, 0, sizeof o);
    /* distinct values: 1000 * group + index */
    const struct {
        const char *name;
        double *p;
        int n;
    } ref[] = {{"tau_Nm", o.tau_Nm, CB_N_JOINTS},
               {"f_u_N", o.f_u_N, 3},
               {"f_P_N", o.f_P_N, 3},
               {"zmp_w_m", o.zmp_w_m, 3},
               {"cop_w_m", o.cop_w_m, 3},
               {"T_z_Nm", &o.T_z_Nm, 1},
               {"com_w_m", o.com_w_m, 3},
               {"com_vel", o.com_vel_w_m_s, 3},
               {"f_S_N", &o.f_S_N[0][0], 3 * CB_N_CONTACTS},
               {"contact_w_m", &o.contact_w_m[0][0], 3 * CB_N_CONTACTS},
               {"f_F_N", &o.f_F_N[0][0], 3 * CB_MAX_TASKS},
               {"task_w_m", &o.task_w_m[0][0], 3 * CB_MAX_TASKS},
               {"base_moment", o.base_moment_Nm, 3},
               {"quat_wb", o.quat_wb, 4},
               {"gyro_bias", o.gyro_bias_rad_s, 3},
               {"base_rpy", o.base_rpy_w_rad, 3},
               {"world_yaw", &o.world_yaw_rad, 1},
               {"origin_est", o.origin_est_m, 3},
               {"imu_resid", o.imu_resid_rad_s, 3}};
    const int nref = (int)(sizeof ref / sizeof ref[0]);
    assert_int_equal(nref, CM_WBC_OUT_N_GROUPS);
    for (int g = 0; g < nref; ++g) {
        for (int i = 0; i < ref[g].n; ++i) {
            ref[g].p[i] = 1000.0 * g + i;
        }
    }
    o.status = CB_ERR_NAN;
    o.flags = WBC_OUT_TIME_RESET;
    o.mode = WBC_MODE_BALANCE;
    o.n_contacts_active = 5;
    o.tau_saturated[3] = o.tau_saturated[33] = 1;
    o.contact_pushing[7] = 1;
    o.contact_friction_ok[0] = 1;
    o.imu_fault = WBC_IMU_RATE;
    cm_wbc_pack_out(&o, s_buf);
    int off = 0;
    for (int g = 0; g < CM_WBC_OUT_N_GROUPS; ++g) {
        int k = 0;
        while (k < nref && strcmp(ref[k].name, cm_wbc_out_groups[g].name) != 0) {
            ++k;
        }
        assert_true(k < nref);
        assert_int_equal(cm_wbc_out_groups[g].n, ref[k].n);
        for (int i = 0; i < ref[k].n; ++i) {
            double x;
            memcpy(&x, s_buf + 8 * (off + i), 8);
            assert_near(x, ref[k].p[i], 0.0);
        }
        off += ref[k].n;
    }
    assert_int_equal(off, CM_WBC_OUT_DOUBLES);
    int32_t iv[CM_WBC_OUT_INTS];
    memcpy(iv, s_buf + 8 * CM_WBC_OUT_DOUBLES, sizeof iv);
    assert_int_equal(iv[0], CB_ERR_NAN);
    assert_int_equal(iv[1], WBC_OUT_TIME_RESET);
    assert_int_equal(iv[2], WBC_MODE_BALANCE);
    assert_int_equal(iv[3], 5);
    assert_int_equal((uint32_t)iv[4], 1u << 3);
    assert_int_equal((uint32_t)iv[5], 1u << (33 - 32));
    assert_int_equal((uint32_t)iv[6], 1u << 7);
    assert_int_equal((uint32_t)iv[7], 1u);
    assert_int_equal(iv[8], WBC_IMU_RATE);
}

static cb_rawrec_t s_rec;
#define LEN0 40
#define LEN1 24
static void fill_rec(uint8_t *p, uint32_t i)
{
    for (int k = 0; k < LEN0 + LEN1; ++k) {
        p[k] = (uint8_t)(i * 31u + (uint32_t)k * 7u + (k >= LEN0 ? 128u : 0u));
    }
}

static long read_file(const char *path, uint8_t *buf, long max)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    const long n = (long)fread(buf, 1, (size_t)max, f);
    fclose(f);
    return n;
}

static void test_recorder_order_and_split(void **st)
{
    (void)st;
    char d[] = "/tmp/cb_rawrec_XXXXXX", p0[64], p1[64];
    assert_non_null(mkdtemp(d));
    snprintf(p0, sizeof p0, "%s/a.bin", d);
    snprintf(p1, sizeof p1, "%s/b.bin", d);
    assert_int_equal(cb_rawrec_start(&s_rec, p0, "HDRA", 4, LEN0, p1, "HB", 2, LEN1), CB_OK);
    const uint32_t n = 3000;
    uint32_t pushed = 0;
    while (pushed < n) {
        uint8_t *p = cb_rawrec_reserve(&s_rec);
        if (p == NULL) { /* the writer sleeps 1 ms between drains: wait for it */
            usleep(200);
            continue;
        }
        fill_rec(p, pushed++);
        cb_rawrec_commit(&s_rec);
    }
    cb_rawrec_stats_t stt;
    assert_int_equal(cb_rawrec_stop(&s_rec, &stt), CB_OK);
    assert_int_equal(stt.written, n);
    assert_int_equal(stt.dropped, 0);
    assert_int_equal(stt.errors, 0);
    static uint8_t a[4 + 3000 * LEN0 + 1], b[2 + 3000 * LEN1 + 1];
    assert_int_equal(read_file(p0, a, sizeof a), 4 + n * LEN0);
    assert_int_equal(read_file(p1, b, sizeof b), 2 + n * LEN1);
    assert_memory_equal(a, "HDRA", 4);
    assert_memory_equal(b, "HB", 2);
    uint8_t r[LEN0 + LEN1];
    for (uint32_t i = 0; i < n; ++i) {
        fill_rec(r, i);
        assert_memory_equal(a + 4 + i * LEN0, r, LEN0);
        assert_memory_equal(b + 2 + i * LEN1, r + LEN0, LEN1);
    }
    unlink(p0);
    unlink(p1);
    rmdir(d);
    /* bad arguments */
    assert_int_equal(cb_rawrec_start(&s_rec, p0, NULL, 0, CB_RAWREC_MAX_LEN, p1, NULL, 0, 1),
                     CB_ERR_ARG);
    assert_null(cb_rawrec_reserve(&s_rec));
}

/* a reader that opens the FIFO at once (so the recorder's fopen returns) and reads only when
 * released */
static char s_fifo[64];
static atomic_int s_release;
static long s_fifo_got;
static uint8_t s_fifo_buf[4 << 20];
static void *fifo_reader(void *arg)
{
    (void)arg;
    const int fd = open(s_fifo, O_RDONLY);
    while (!atomic_load(&s_release)) {
        usleep(1000);
    }
    long got = 0;
    ssize_t k;
    while ((k = read(fd, s_fifo_buf + got, sizeof s_fifo_buf - (size_t)got)) > 0) {
        got += k;
    }
    close(fd);
    s_fifo_got = got;
    return NULL;
}

static void test_recorder_full_ring_refuses_and_counts(void **st)
{
    (void)st;
    char d[] = "/tmp/cb_rawrec_XXXXXX";
    assert_non_null(mkdtemp(d));
    snprintf(s_fifo, sizeof s_fifo, "%s/fifo", d);
    assert_int_equal(mkfifo(s_fifo, 0600), 0);
    atomic_store(&s_release, 0);
    pthread_t th;
    assert_int_equal(pthread_create(&th, NULL, fifo_reader, NULL), 0);
    assert_int_equal(cb_rawrec_start(&s_rec, s_fifo, NULL, 0, LEN0 + LEN1, NULL, NULL, 0, 0),
                     CB_OK);
    /* the writer blocks once the pipe (64 KiB on Linux) is full; the ring then fills */
    uint32_t pushed = 0, refused = 0;
    for (int tries = 0; tries < 200000 && refused == 0; ++tries) {
        uint8_t *p = cb_rawrec_reserve(&s_rec);
        if (p == NULL) {
            refused = 1;
            break;
        }
        fill_rec(p, pushed++);
        cb_rawrec_commit(&s_rec);
        if (pushed % 64 == 0) {
            usleep(2000); /* let the writer move what it can into the pipe */
        }
    }
    assert_int_equal(refused, 1);
    assert_true(pushed >= CB_RAWREC_SLOTS - 1);
    assert_true(pushed <= CB_RAWREC_SLOTS - 1 + (1u << 20) / (LEN0 + LEN1));
    cb_rawrec_drop(&s_rec);
    atomic_store(&s_release, 1);
    cb_rawrec_stats_t stt;
    assert_int_equal(cb_rawrec_stop(&s_rec, &stt), CB_OK);
    pthread_join(th, NULL);
    assert_int_equal(stt.written, pushed);
    assert_int_equal(stt.dropped, 1);
    assert_int_equal(s_fifo_got, (long)pushed * (LEN0 + LEN1));
    uint8_t r[LEN0 + LEN1];
    for (uint32_t i = 0; i < pushed; ++i) {
        fill_rec(r, i);
        assert_memory_equal(s_fifo_buf + i * (LEN0 + LEN1), r, LEN0 + LEN1);
    }
    unlink(s_fifo);
    rmdir(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_input_record_carries_every_field),
        cmocka_unit_test(test_config_header_carries_every_field),
        cmocka_unit_test(test_output_groups_match_the_struct),
        cmocka_unit_test(test_recorder_order_and_split),
        cmocka_unit_test(test_recorder_full_ring_refuses_and_counts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

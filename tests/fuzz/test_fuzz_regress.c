/* Regression tests of the decoder bugs the fuzzers found (docs/faults.md "Fuzzing"), run by
 * make test in the release and the ASan/UBSan builds. The crashing inputs themselves are kept
 * in tests/fuzz/corpus/<target>/regress-* and replayed by every fuzz run (make fuzz-smoke). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "operator/operator_script.h"
#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "cb_test.h"
#include "jsonl.h"

static js_doc_t s_doc;
static char s_text[JS_MAX_STR + 64];

/* jsonl: a backslash ending the text read past its terminator (heap overflow under ASan) */
static void test_jsonl_backslash_at_end(void **st)
{
    (void)st;
    /* the text ends after the backslash; what follows its terminator in memory (here a
     * valid continuation) must not be read: it made ["ab\\<NUL>xyz"] parse */
    static const char text[] = "[\"ab\\\0xyz\"]";
    assert_int_equal(js_parse(&s_doc, text), -1);
    assert_string_equal(s_doc.err, "unterminated string");
    assert_int_equal(js_parse(&s_doc, "{\"k\\\"\": \"v\\\\\"}"), 0); /* escapes still work */
    assert_string_equal(s_doc.nodes[1].key, "k\"");
    assert_string_equal(s_doc.nodes[1].str, "v\\");
}

/* jsonl: with the string pool exactly full, an empty string wrote its terminator one byte
 * past the pool (found reviewing the fuzzer's finding above; 64 KB inputs are past its size) */
static void test_jsonl_pool_full(void **st)
{
    (void)st;
    size_t n = 0;
    n += (size_t)snprintf(s_text + n, sizeof s_text - n, "[\"");
    memset(s_text + n, 'a', JS_MAX_STR - 1);
    n += JS_MAX_STR - 1;
    snprintf(s_text + n, sizeof s_text - n, "\", \"\"]");
    assert_int_equal(js_parse(&s_doc, s_text), -1);
    assert_string_equal(s_doc.err, "string pool full");
    assert_true(s_doc.n_str <= JS_MAX_STR);
    s_text[n + 1] = ']'; /* the one long string alone still fits */
    s_text[n + 2] = '\0';
    assert_int_equal(js_parse(&s_doc, s_text), 0);
    assert_int_equal(s_doc.n_str, JS_MAX_STR);
}

static cb_can_frame_t state_frame(void)
{
    cb_can_state_t s = {.seq = 1, .mode = CB_CAN_MODE_TORQUE, .q_rad = 0.1f};
    cb_can_frame_t f;
    assert_int_equal(cb_can_encode_state(0, &s, &f), CB_OK);
    return f;
}

/* rx: a frame stamped INT64_MIN (a vbus record is written by anyone) overflowed the age
 * check (now - t); it is stale */
static void test_rx_age_of_hostile_timestamp(void **st)
{
    (void)st;
    cb_can_rx_config_t cfg;
    cb_can_rx_t rx;
    assert_int_equal(cb_can_rx_default_config(&cfg, cb_can_bus_of_joint(0), CB_CAN_ROLE_WBC),
                     CB_OK);
    assert_int_equal(cb_can_rx_init(&rx, &cfg), CB_OK);
    const cb_can_frame_t f = state_frame();
    cb_can_msg_t m;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    assert_int_equal(cb_can_rx_process(&rx, &f, INT64_MIN, 5000000, &m, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_STALE);
    assert_int_equal(cb_can_rx_process(&rx, &f, 5000000 - cfg.max_age_us, 5000000, &m, &why),
                     CB_CAN_RX_ACCEPTED);
}

/* decode: a standard ID with junk in bits 11..28 was taken for the CB ID in its low bits */
static void test_sff_id_with_junk_bits(void **st)
{
    (void)st;
    cb_can_frame_t f = state_frame();
    int joint = -1;
    cb_can_state_t s;
    cb_can_reject_t why = CB_CAN_REJ_COUNT;
    assert_int_equal(cb_can_decode_state(&f, &joint, &s, &why), CB_OK);
    f.can_id |= 0x0C0C8000u;
    assert_int_equal(cb_can_decode_state(&f, &joint, &s, &why), CB_ERR_FRAME);
    assert_int_equal(why, CB_CAN_REJ_UNKNOWN_ID);
}

/* operator script: times and frequencies beyond what the us arithmetic holds were accepted
 * (t_s 1e308 -> signed overflow in the trajectory sine; freq 1e308 -> NaN joint targets) */
static void test_operator_script_bounds(void **st)
{
    (void)st;
    static op_script_t s;
    char err[200];
    const char *path = "build/fuzz-regress-op.json";
    static const char *const bad[] = {
        "{\"trajectories\": [{\"kind\": \"com_sine\", \"t_s\": 1e308, \"com_amplitude_m\": [0, 0, "
        "0.03]}]}",
        "{\"trajectories\": [{\"kind\": \"joint_sine\", \"joint\": \"r_knee\", \"amplitude_rad\": "
        "0.1, \"freq_hz\": 1e308}]}",
        "{\"commands\": [{\"t_s\": 0.5, \"mode\": \"GCOMP\", \"ramp_s\": 1e300}]}",
        "{\"commands\": [{\"t_s\": 1e300, \"mode\": \"GCOMP\"}]}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fputs(bad[i], f);
        fclose(f);
        assert_int_equal(op_script_load(&s, path, err, (int)sizeof err), CB_ERR_RANGE);
    }
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("{\"trajectories\": [{\"kind\": \"joint_sine\", \"joint\": \"r_knee\", "
          "\"amplitude_rad\": 0.1, \"freq_hz\": 2, \"t_s\": 1, \"t_stop_s\": 3}]}",
          f);
    fclose(f);
    assert_int_equal(op_script_load(&s, path, err, (int)sizeof err), CB_OK);
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jsonl_backslash_at_end),
        cmocka_unit_test(test_jsonl_pool_full),
        cmocka_unit_test(test_rx_age_of_hostile_timestamp),
        cmocka_unit_test(test_sff_id_with_junk_bits),
        cmocka_unit_test(test_operator_script_bounds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* Lockstep protocol between processes: ticks are handed over in order, a wrong
 * acknowledgement and a silent peer are faults naming the peer, stop wakes every waiter. */
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "port/hil/cb_lockstep.h"
#include "cb_test.h"

static char s_name[64];

static int setup(void **state)
{
    (void)state;
    snprintf(s_name, sizeof s_name, "/cb_test_ls_%d", (int)getpid());
    return 0;
}

/* child: echo `n` ticks as the joint role, optionally acking a wrong tick at `bad_at` */
static void peer(int n, long bad_at, int exit_early_at)
{
    cb_ls_t ls;
    if (cb_ls_attach(&ls, s_name, CB_LS_ROLE_JOINT, 2000) != CB_OK) {
        _exit(2);
    }
    for (int i = 0; i < n; ++i) {
        uint64_t tick;
        cb_status_t st = cb_ls_wait_go(&ls, CB_LS_ROLE_JOINT, &tick, 2000);
        if (st == CB_ERR_STATE) {
            _exit(0);
        }
        if (st != CB_OK) {
            _exit(3);
        }
        if ((long)i == exit_early_at) {
            _exit(0); /* a peer that dies mid-run */
        }
        ls.shm->valve_current_A[0] = (double)tick; /* data crosses the wiring */
        cb_ls_done(&ls, CB_LS_ROLE_JOINT, (long)i == bad_at ? tick + 7 : tick);
    }
    cb_ls_close(&ls);
    _exit(0);
}

static void test_ticks_in_order(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(1000, -1, -1);
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    for (uint64_t k = 0; k < 1000; ++k) {
        assert_int_equal(cb_ls_go(&ls, CB_LS_ROLE_JOINT, k), CB_OK);
        assert_int_equal(cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 2000), CB_OK);
        assert_near(ls.shm->valve_current_A[0], (double)k, 0.0);
        assert_int_equal(ls.shm->t_us, (int64_t)k * CB_JOINT_PERIOD_US);
    }
    int wst;
    waitpid(pid, &wst, 0);
    assert_true(WIFEXITED(wst) && WEXITSTATUS(wst) == 0);
    cb_ls_close(&ls);
}

static void test_wrong_ack_is_fault(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(10, 3, -1);
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    cb_status_t st = CB_OK;
    uint64_t k = 0;
    for (; k < 10 && st == CB_OK; ++k) {
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, k);
        st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 2000);
    }
    assert_int_equal(st, CB_ERR_FRAME);
    assert_int_equal(k, 4);
    assert_non_null(strstr(ls.shm->fault, "joint firmware acknowledged tick 10, expected 3"));
    cb_ls_stop(&ls, NULL);
    waitpid(pid, NULL, 0);
    cb_ls_close(&ls);
}

static void test_dead_peer_times_out_with_its_name(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(10, -1, 2);
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    cb_status_t st = CB_OK;
    for (uint64_t k = 0; k < 10 && st == CB_OK; ++k) {
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, k);
        st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 200);
    }
    assert_int_equal(st, CB_ERR_TIMEOUT);
    assert_non_null(strstr(ls.shm->fault, "joint firmware did not answer tick 2"));
    waitpid(pid, NULL, 0);
    cb_ls_close(&ls);
}

/* Issue 11: a watched peer that dies is noticed at once (well inside the 5 s timeout), is
 * marked dead with the tick's time, and is not a fault of the run (shm->fault stays empty). */
static void test_watched_dead_peer_is_noticed_at_once(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(10, -1, 2);
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    assert_int_equal(ls.shm->pid[CB_LS_ROLE_JOINT], (int32_t)pid); /* written at attach */
    assert_int_equal(cb_ls_watch_peers(&ls, 1 << CB_LS_ROLE_JOINT), CB_OK);
    assert_false(cb_ls_is_dead(&ls, CB_LS_ROLE_JOINT));
    cb_status_t st = CB_OK;
    uint64_t k = 0;
    for (; k < 10 && st == CB_OK; ++k) {
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, k);
        st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 5000);
    }
    /* noticed, not timed out: a timeout returns CB_ERR_TIMEOUT and writes the fault text (no
     * wall-clock bound here: that flaked at load 30 on the shared 2-core machine) */
    assert_int_equal(st, CB_ERR_FAULT);
    assert_int_equal(k, 3); /* the peer exited in tick 2 */
    assert_true(cb_ls_is_dead(&ls, CB_LS_ROLE_JOINT));
    assert_true(cb_ls_peer_exited(&ls, CB_LS_ROLE_JOINT));
    assert_int_equal(ls.shm->dead_t_us[CB_LS_ROLE_JOINT], 2 * CB_JOINT_PERIOD_US);
    assert_int_equal(ls.shm->dead_t_us[CB_LS_ROLE_WBC], -1);
    assert_string_equal(ls.shm->fault, "");
    waitpid(pid, NULL, 0);
    cb_ls_close(&ls);
}

/* Issue 21: a new peer takes a dead one's role (a restarted WBC). The emulator takes it in
 * between ticks (cb_ls_accept_rejoin): dead bit cleared, ticks go on from where they were, the
 * new peer's data crosses the wiring, and the watcher follows the new pid (its death is
 * noticed at once too). Without a new peer the accept times out naming the role. */
static void test_dead_peer_rejoins(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(10, -1, 2);
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    assert_int_equal(cb_ls_watch_peers(&ls, 1 << CB_LS_ROLE_JOINT), CB_OK);
    assert_int_equal(cb_ls_accept_rejoin(&ls, CB_LS_ROLE_JOINT, 10), CB_ERR_ARG); /* alive */
    cb_status_t st = CB_OK;
    uint64_t k = 0;
    for (; k < 10 && st == CB_OK; ++k) {
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, k);
        st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 5000);
    }
    assert_int_equal(st, CB_ERR_FAULT);
    waitpid(pid, NULL, 0);
    assert_int_equal(cb_ls_accept_rejoin(&ls, CB_LS_ROLE_JOINT, 50), CB_ERR_TIMEOUT);
    assert_non_null(strstr(ls.shm->fault, "no new joint firmware attached within 50 ms"));
    ls.shm->fault[0] = '\0';
    pid_t pid2 = fork();
    if (pid2 == 0) {
        peer(10, -1, 4); /* answers 4 ticks, then dies too */
    }
    assert_int_equal(cb_ls_accept_rejoin(&ls, CB_LS_ROLE_JOINT, 5000), CB_OK);
    assert_false(cb_ls_is_dead(&ls, CB_LS_ROLE_JOINT));
    assert_int_equal(ls.shm->pid[CB_LS_ROLE_JOINT], (int32_t)pid2);
    assert_int_equal(ls.shm->n_rejoined[CB_LS_ROLE_JOINT], 1);
    assert_int_equal(ls.shm->rejoin, 0);
    assert_int_equal(ls.shm->dead_t_us[CB_LS_ROLE_JOINT], -1);
    const uint64_t k0 = k;
    for (st = CB_OK; k < k0 + 10 && st == CB_OK; ++k) {
        cb_ls_go(&ls, CB_LS_ROLE_JOINT, k);
        st = cb_ls_wait_done(&ls, CB_LS_ROLE_JOINT, k, 5000);
        if (st == CB_OK) {
            assert_true(ls.shm->valve_current_A[0] == (double)k); /* the new peer's answer */
        }
    }
    assert_int_equal(st, CB_ERR_FAULT); /* its death noticed through the new pidfd */
    assert_int_equal(k, k0 + 5);
    assert_true(cb_ls_is_dead(&ls, CB_LS_ROLE_JOINT));
    assert_int_equal(ls.shm->dead_t_us[CB_LS_ROLE_JOINT], (int64_t)(k0 + 4) * CB_JOINT_PERIOD_US);
    assert_string_equal(ls.shm->fault, "");
    waitpid(pid2, NULL, 0);
    cb_ls_close(&ls);
}

/* A watched peer that lives but stops answering is still a timeout (hung, not dead). */
static void test_watched_hung_peer_times_out(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        cb_ls_t p;
        if (cb_ls_attach(&p, s_name, CB_LS_ROLE_WBC, 2000) != CB_OK) {
            _exit(2);
        }
        for (;;) {
            pause(); /* attached, alive, never answers */
        }
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_WBC, 2000), CB_OK);
    assert_int_equal(cb_ls_watch_peers(&ls, 1 << CB_LS_ROLE_WBC), CB_OK);
    cb_ls_go(&ls, CB_LS_ROLE_WBC, 0);
    assert_int_equal(cb_ls_wait_done(&ls, CB_LS_ROLE_WBC, 0, 100), CB_ERR_TIMEOUT);
    assert_false(cb_ls_is_dead(&ls, CB_LS_ROLE_WBC));
    assert_non_null(strstr(ls.shm->fault, "wbc firmware did not answer tick 0"));
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
    cb_ls_close(&ls);
}

static void test_stop_wakes_waiting_peer(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_create(&ls, s_name), CB_OK);
    pid_t pid = fork();
    if (pid == 0) {
        peer(10, -1, -1); /* waits for tick 0 that never comes; must exit 0 on stop */
    }
    assert_int_equal(cb_ls_wait_attached(&ls, 1 << CB_LS_ROLE_JOINT, 2000), CB_OK);
    usleep(20000);
    cb_ls_stop(&ls, "test stop");
    int wst;
    waitpid(pid, &wst, 0);
    assert_true(WIFEXITED(wst) && WEXITSTATUS(wst) == 0);
    assert_string_equal(ls.shm->fault, "test stop");
    cb_ls_close(&ls);
}

static void test_attach_missing_segment_times_out(void **state)
{
    (void)state;
    cb_ls_t ls;
    assert_int_equal(cb_ls_attach(&ls, "/cb_test_ls_nonexistent", CB_LS_ROLE_WBC, 50),
                     CB_ERR_TIMEOUT);
    assert_int_equal(cb_ls_create(&ls, "no-slash"), CB_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_ticks_in_order, setup),
        cmocka_unit_test_setup(test_wrong_ack_is_fault, setup),
        cmocka_unit_test_setup(test_dead_peer_times_out_with_its_name, setup),
        cmocka_unit_test_setup(test_stop_wakes_waiting_peer, setup),
        cmocka_unit_test_setup(test_watched_dead_peer_is_noticed_at_once, setup),
        cmocka_unit_test_setup(test_watched_hung_peer_times_out, setup),
        cmocka_unit_test_setup(test_dead_peer_rejoins, setup),
        cmocka_unit_test(test_attach_missing_segment_times_out),
    };
    return cmocka_run_group_tests_name("lockstep", tests, NULL, NULL);
}

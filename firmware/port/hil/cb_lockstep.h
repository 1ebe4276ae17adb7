/**
 * @file cb_lockstep.h
 * @brief Lockstep tick protocol and the emulated 5 kHz "wiring" between the emulator (time
 *        master), the joint-board firmware process and the WBC firmware process.
 *
 * One POSIX shared-memory segment per run (/dev/shm/<name>), created by the emulator.
 * Per physics tick k (t = k * CB_JOINT_PERIOD_US):
 *
 *   emulator : write sensors(k)       -> post JOINT_GO(k)
 *   joints   : wait JOINT_GO(k), run the 34 boards (CAN rx/tx), write valve currents,
 *              post JOINT_DONE(k)
 *   emulator : wait JOINT_DONE(k); if k % CB_WBC_DIVISOR == 0 post WBC_GO(k)
 *   wbc      : wait WBC_GO(k), read CAN states, wbc_step, send CAN commands, post WBC_DONE(k)
 *   emulator : physics step k -> k+1 (in parallel with the WBC), then wait WBC_DONE(k)
 *
 * Every hand-over carries the tick number: a peer acknowledging a tick other than the one
 * asked for is a protocol fault. A wait that exceeds its timeout is a fault (the peer died or
 * hung), reported with the role that failed. `stop` ends every peer cleanly.
 *
 * Dead peers (issue 11, docs/faults.md): a peer writes its pid into the segment when it
 * attaches; the emulator opens a pidfd on it (cb_ls_watch_peers) and a watcher thread blocks
 * in poll() on them: when a peer exits, the thread posts that peer's `done` semaphore, so the
 * emulator's wait returns at once (no polling, no cost while every peer lives). A peer that has
 * exited is marked dead (CB_ERR_FAULT, `dead` bit, `dead_t_us`): the emulator keeps stepping
 * without it, so the survivors' response to the death can be seen. Without pidfd_open (kernels
 * < 5.3) the wait checks /proc/<pid>/stat every CB_LS_DEAD_POLL_US instead. A peer that lives
 * but does not answer is still a timeout (hung).
 *
 * Rejoin (issue 21, a restarted WBC): a peer that attaches in a role that has already attached
 * writes its pid and sets that role's `rejoin` bit. The emulator takes it in where it chooses
 * (cb_ls_accept_rejoin, between two ticks): only a role marked dead; the role's semaphores are
 * drained (the watcher's wake-up post, a stale ack), its pidfd moved to the new pid, `dead` and
 * `exited` cleared, and the next cb_ls_go hands the new peer its first tick.
 */
#ifndef CB_LOCKSTEP_H
#define CB_LOCKSTEP_H

#include <pthread.h>
#include <semaphore.h>
#include <stddef.h>
#include <stdint.h>

#include "cb_config.h"
#include "cb_status.h"

#define CB_LS_MAGIC 0x43424c53u /* "CBLS" */
#define CB_LS_VERSION 4u /* 2: supply_Pa, peer pids and deaths; 3: sole F/T sensors; 4: rejoin */

typedef enum { CB_LS_ROLE_JOINT = 0, CB_LS_ROLE_WBC = 1, CB_LS_N_ROLES = 2 } cb_ls_role_t;

/** Sensor wiring of one joint board, sampled by the emulator every tick. */
typedef struct {
    int32_t encoder_counts; /**< joint angle, CB_LS_ENCODER_COUNTS_PER_REV per revolution */
    double rod_force_N;     /**< actuator rod load cell */
    double p_a_Pa, p_b_Pa;  /**< chamber pressures (optional sensors) */
} cb_wire_joint_sensor_t;

/** Encoder resolution of the emulated joint encoders (17 bit). */
#define CB_LS_ENCODER_COUNTS_PER_REV 131072

/** The shared segment. Plain data + process-shared semaphores; no pointers inside. */
typedef struct {
    uint32_t magic, version, n_joints, wbc_divisor;
    volatile int32_t stop;     /**< set by anyone: every peer exits at its next wait */
    volatile int32_t attached; /**< bit per role, set when a peer attaches */
    int64_t t_us;              /**< simulated time of the current tick */
    uint64_t tick;             /**< current tick number */
    uint64_t ack[CB_LS_N_ROLES];
    /* emulator -> boards */
    cb_wire_joint_sensor_t joint[CB_N_JOINTS];
    /* emulator -> WBC (IMU on the pelvis, base frame) */
    double gyro_rad_s[3], accel_m_s2[3];
    /** emulator -> boards and WBC: hydraulic supply pressure at the manifold (Pa, absolute;
     *  0 when the run has no hydraulics, actuation "torque") */
    double supply_Pa;
    /* boards -> emulator */
    double valve_current_A[CB_N_JOINTS];
    /** ideal-actuator debugging path (scenario "actuation": "torque"): torque the boards
     *  would ask of a perfect actuator, applied directly; not used with hydraulic valves */
    double tau_ideal_Nm[CB_N_JOINTS];
    /* WBC -> emulator, for the progress display only (never read by control code) */
    int32_t wbc_mode;        /**< cmd_mode_t of the WBC's mode machine */
    double wbc_com_err_xy_m; /**< horizontal |CoM estimate - CoM target| (m) */
    double wbc_com_err_z_m;  /**< CoM estimate - CoM target, height (m) */
    int32_t wbc_height_ctrl; /**< 1 if the CoM height is under PD control (K_PC,z > 0) */
    /* peers and their deaths (issue 11) */
    volatile int32_t pid[CB_LS_N_ROLES]; /**< written by each peer before it attaches */
    volatile int32_t dead;               /**< bit per role: the emulator saw it exit */
    int64_t dead_t_us[CB_LS_N_ROLES];    /**< simulated time the death was noticed, -1 */
    volatile int32_t rejoin; /**< bit per role: a new peer attached in that role (issue 21) */
    int32_t n_rejoined[CB_LS_N_ROLES]; /**< rejoins the emulator accepted */
    /* emulator -> WBC: the 6-axis force/torque sensor in each foot (0 right, 1 left), sampled
     * with the other sensors of the tick: force on the foot from the ground and moment about
     * the sole's bottom centre, both in the foot-link frame (N, N m). Read only by the
     * position-based baseline (firmware/wbc/posbal.h, issue 14); the compliant WBC needs no
     * contact-force measurement (paper §VI, benefit 1). */
    double sole_ft_force_N[2][3];
    double sole_ft_moment_Nm[2][3];
    sem_t go[CB_LS_N_ROLES], done[CB_LS_N_ROLES];
    char fault[160]; /**< first fault message, "" if none */
} cb_ls_shm_t;

typedef struct {
    cb_ls_shm_t *shm;
    int owner; /**< 1 for the emulator (creates and unlinks) */
    char name[64];
    int pidfd[CB_LS_N_ROLES];  /**< emulator: pidfd of each peer (-1: none, /proc polling) */
    int watch[CB_LS_N_ROLES];  /**< emulator: 1 if the peer's liveness is watched */
    int exited[CB_LS_N_ROLES]; /**< emulator: set by the watcher thread (atomic access) */
    int wake_fd[2];            /**< emulator: pipe that stops the watcher thread */
    int watcher_on;            /**< emulator: the watcher thread runs */
    pthread_t watcher;
} cb_ls_t;

/** Without pidfds: while waiting for a watched peer, its liveness is checked this often (us). */
#define CB_LS_DEAD_POLL_US 500

/** Emulator: create (or replace) the segment `name` (e.g. "/cb_hil_1234"). */
cb_status_t cb_ls_create(cb_ls_t *ls, const char *name);
/** Peer: attach to an existing segment, waiting up to timeout_ms for it to appear. */
cb_status_t cb_ls_attach(cb_ls_t *ls, const char *name, cb_ls_role_t role, int timeout_ms);
/** What a peer checks on attach, over the first `size` bytes of a segment (pure, fuzzed by
 *  tests/fuzz): CB_OK; CB_ERR_TIMEOUT if it is not (yet) published (shorter than
 *  cb_ls_shm_t, no magic); CB_ERR_STATE if it comes from another version, model or
 *  configuration, or its fault text is not terminated. */
cb_status_t cb_ls_validate_header(const void *seg, size_t size);
/** Detach; the owner also unlinks the segment. */
void cb_ls_close(cb_ls_t *ls);

/** CPU time (user + system) this process has used so far, s: each HIL process reports it at
 *  exit, so a run's cost splits into emulator, joint boards and WBC (campaign reports). */
double cb_ls_cpu_s(void);

/** Emulator: wait until all roles in `role_mask` have attached. */
cb_status_t cb_ls_wait_attached(cb_ls_t *ls, int role_mask, int timeout_ms);
/** Emulator, after cb_ls_wait_attached: watch the peers in role_mask (pidfd on the pid each
 *  wrote at attach; falls back to /proc/<pid>/stat on kernels without pidfd_open). */
cb_status_t cb_ls_watch_peers(cb_ls_t *ls, int role_mask);
/** 1 if the watched peer `role` has exited (or was marked dead), else 0. Cheap: one poll(). */
int cb_ls_peer_exited(cb_ls_t *ls, cb_ls_role_t role);
/** 1 if `role` has been marked dead in the segment. */
int cb_ls_is_dead(const cb_ls_t *ls, cb_ls_role_t role);
/** Emulator, between ticks: take in the new peer of the dead `role` (see "Rejoin" above),
 *  waiting up to timeout_ms for it to attach. CB_OK; CB_ERR_ARG if the role is not dead;
 *  CB_ERR_TIMEOUT (shm->fault says so) or CB_ERR_STATE (the run was stopped). */
cb_status_t cb_ls_accept_rejoin(cb_ls_t *ls, cb_ls_role_t role, int timeout_ms);
/** 1 if a new peer has attached in `role` and waits to be taken in (cb_ls_accept_rejoin). */
int cb_ls_rejoin_pending(const cb_ls_t *ls, cb_ls_role_t role);

/** Emulator: hand tick `tick` to `role`. */
cb_status_t cb_ls_go(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick);
/** Emulator: wait for `role` to acknowledge `tick`. CB_ERR_TIMEOUT / CB_ERR_FRAME (wrong
 *  tick) / CB_ERR_STATE (stopped) on failure, with shm->fault filled in. CB_ERR_FAULT: the
 *  watched peer exited (it is marked dead with dead_t_us = the tick's time; shm->fault is
 *  not set: the run may go on without it). */
cb_status_t cb_ls_wait_done(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick, int timeout_ms);

/** Peer: wait for the next tick. Returns CB_OK with *tick set, CB_ERR_STATE when the run
 *  was stopped, CB_ERR_TIMEOUT if the emulator went silent. */
cb_status_t cb_ls_wait_go(cb_ls_t *ls, cb_ls_role_t role, uint64_t *tick, int timeout_ms);
/** Peer: acknowledge `tick`. */
cb_status_t cb_ls_done(cb_ls_t *ls, cb_ls_role_t role, uint64_t tick);

/** Anyone: stop the run (wakes every waiter), recording `why` if no fault was recorded. */
void cb_ls_stop(cb_ls_t *ls, const char *why);

const char *cb_ls_role_name(cb_ls_role_t role);

#endif /* CB_LOCKSTEP_H */

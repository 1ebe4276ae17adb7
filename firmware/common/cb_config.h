/**
 * @file cb_config.h
 * @brief One definition of every rate and size used by the firmware, the emulator and the
 *        tools (STYLE.md #4). Derived rates come from divisors, never from a second constant.
 *        Robot dimensions (joint count, contact count) come from the generated model tables.
 */
#ifndef CB_CONFIG_H
#define CB_CONFIG_H

#include "cb_model.h"

/** Local joint loop / physics step period: 5 kHz (paper §IV-A). */
#define CB_JOINT_PERIOD_US 200
/** Whole-body loop runs once every this many joint ticks. */
#define CB_WBC_DIVISOR 5
/** Whole-body loop period: 1 kHz (paper §IV-A, "all control processes within 1 ms"). */
#define CB_WBC_PERIOD_US (CB_JOINT_PERIOD_US * CB_WBC_DIVISOR)

#define CB_JOINT_DT_S (CB_JOINT_PERIOD_US * 1e-6)
#define CB_WBC_DT_S (CB_WBC_PERIOD_US * 1e-6)

/** Upper bound on active ground contact points handled by the WBC (compile-time). */
#define CB_MAX_CONTACTS 16
/** Upper bound on reaching / force interaction tasks (paper §III-B, beta). */
#define CB_MAX_TASKS 4

/** Standard gravity (m/s^2); gravity acts along -z of the world frame. */
#define CB_GRAVITY_M_S2 9.81

#endif /* CB_CONFIG_H */

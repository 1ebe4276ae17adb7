/**
 * @file cbsim_mj.h
 * @brief Internal: the MuJoCo backend of cbsim (hil/sim/cbsim_mj.c, docs/cross_sim.md).
 *        cbsim.c dispatches every public call here when cbsim_config_t.engine is
 *        CBSIM_ENGINE_MUJOCO; the semantics are those of cbsim.h.
 */
#ifndef CBSIM_MJ_H
#define CBSIM_MJ_H

#include "cbsim.h"

/** cfg is already validated (cbsim_init). */
cb_status_t cbsim_mj_init(cbsim_t *sim, const cbsim_config_t *cfg);
cb_status_t cbsim_mj_step(cbsim_t *sim, const cbsim_actuation_t *in, cbsim_sensors_t *sens,
                          cbsim_truth_t *truth);
cb_status_t cbsim_mj_observe(const cbsim_t *sim, cbsim_sensors_t *sens, cbsim_truth_t *truth);
cb_status_t cbsim_mj_get_profile(const cbsim_t *sim, cbsim_profile_t *prof);
cb_status_t cbsim_mj_add_push(cbsim_t *sim, const cbsim_push_t *push, int *slot);
void cbsim_mj_destroy(cbsim_t *sim);
cb_status_t cbsim_mj_set_supply_Pa(cbsim_t *sim, double supply_Pa);
double cbsim_mj_supply_Pa(const cbsim_t *sim);
cb_status_t cbsim_mj_set_valve_fault(cbsim_t *sim, int joint, const cbsim_valve_fault_t *f);
/** MuJoCo's version string ("4.0.0"). */
const char *cbsim_mj_version(void);
/** The contact solref/solimp the backend derives from cfg (docs/cross_sim.md): time constant,
 *  damping ratio, impedance d, and the sink the standing robot is placed at (ODE's, m). */
void cbsim_mj_contact_params(const cbsim_config_t *cfg, double *timeconst, double *dampratio,
                             double *d, double *sink_m);

#endif /* CBSIM_MJ_H */

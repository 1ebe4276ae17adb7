/* cbsim on MuJoCo: the second, independent physics engine of the emulator (docs/cross_sim.md).
 *
 * The world is the MJCF that tools/model/gen_mjcf.py generates from proto/model/cb.urdf
 * (build/gen/cb_mujoco_xml.c, checked against Pinocchio by tests/sim/test_mujoco_model.py).
 * Everything around the rigid-body dynamics is the ODE backend's: the same cbhyd actuators
 * (cbsim_hyd.h), the same sensor model and noise generator (seeded the same way, drawn in the
 * same order), the same pushes and hands, the same truth fields. What differs is MuJoCo
 * itself: generalized coordinates (no joint drift), a convex soft-contact model (solref /
 * solimp, elliptic cones) solved by Newton, semi-implicit Euler at the same 0.2 ms step.
 *
 * Contact (docs/cross_sim.md "Contact"): by default each sole corner is the ODE emulator's
 * spring k, damper c in N/m (set_spring_solref), with a small rigid part (impedance 0.1).
 *
 * Step order (mj_step1 / mj_step2 split, so that forces act on the state of time t and the
 * truth is sampled at t + h, as in the ODE backend): the state after init or the previous
 * step has its kinematics, velocities and contacts computed (mj_step1). Each step: actuation
 * (cbhyd at q(t), dq(t)), pushes and hands at t -> mj_step2 (constraint forces of the contacts
 * found at t, integration to t + h) -> the contact forces that acted are read -> mj_step1
 * (kinematics and contacts at t + h) -> truth and sensors at t + h.
 */
#include "cbsim_mj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

#include "cbsim_hyd.h"
#include "math/cb_math3.h"

#define H_S CB_JOINT_DT_S
#define MJ_MAX_CON 192

extern const char cb_mujoco_xml[]; /* build/gen/cb_mujoco_xml.c */

typedef struct {
    double pos[3], normal[3], force[3], depth;
    int geom; /* robot geom */
    int terrain;
} mj_con_t;

struct cbsim_mj {
    cbsim_config_t cfg;
    mjModel *m;
    mjData *d;
    int bid[CB_N_LINKS];   /* MuJoCo body of link l */
    int qadr[CB_N_JOINTS]; /* qpos / qvel address of joint k */
    int dadr[CB_N_JOINTS];
    int *geom_link; /* per geom: robot link or -1 (terrain) */
    int *geom_sole; /* per geom: sole index or -1 */
    int ground, block;
    double link_mass[CB_N_LINKS];
    double total_mass;
    int n_con_all;
    int n_con;
    mj_con_t con[MJ_MAX_CON];
    uint64_t rng;
    int64_t step;
    double tau[CB_N_JOINTS];
    cbsim_hyd_out_t hyd_out[CB_N_JOINTS];
    cbsim_hydbank_t *hyd;
    double supply_Pa;
    cbsim_valve_fault_t vfault[CB_N_JOINTS];
    double imu_vel_prev_w[3];
    double imu_acc_w[3];
    double mom_prev_w[3]; /* hung: total momentum at the previous sample (hanger force) */
    double hanger_f_w[3];
    double hand_center_w[CBSIM_MAX_HANDS][3];
    int hand_started[CBSIM_MAX_HANDS];
    double push_f[CBSIM_MAX_PUSHES][3], push_p[CBSIM_MAX_PUSHES][3];
    double hand_f[CBSIM_MAX_HANDS][3], hand_p[CBSIM_MAX_HANDS][3], hand_t[CBSIM_MAX_HANDS][3];
    int32_t fallen, fall_reason, fall_link;
    double fall_t_s;
    cbsim_sensors_t sens;
    cbsim_truth_t truth;
    cbsim_profile_t prof;
};

/* ---- small maths (as in cbsim.c) --------------------------------------------------------- */

/* the noise generator of cbsim.c (splitmix64 + Box-Muller), the same seed derivation */
static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double rng_uniform(uint64_t *s)
{
    return ((double)(rng_next(s) >> 11) + 0.5) * 0x1.0p-53;
}

static double rng_gauss(uint64_t *s)
{
    double u1 = rng_uniform(s), u2 = rng_uniform(s);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

static double quantise(double x, double res)
{
    return res > 0.0 ? res * round(x / res) : x;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void link_frames(const double *q, const double R0[9], const double p0[3],
                        double R[CB_N_LINKS][9], double p[CB_N_LINKS][3])
{
    memcpy(R[0], R0, sizeof R[0]);
    memcpy(p[0], p0, sizeof p[0]);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        const cb_joint_desc_t *j = &cb_joints[k];
        int a = j->parent_link, c = j->child_link;
        double rq[9], o[3];
        cb_rot_axis_angle(j->axis, q[k], rq);
        cb_m3_mul(R[a], rq, R[c]);
        cb_m3_mul_v(R[a], j->origin_m, o);
        for (int i = 0; i < 3; ++i) {
            p[c][i] = p[a][i] + o[i];
        }
    }
}

static double plane_height(const cbsim_ground_cfg_t *g, double x)
{
    return x * tan(g->slope_rad);
}

static double terrain_height(const cbsim_ground_cfg_t *g, double x, double y)
{
    double z = plane_height(g, x);
    if (g->block_enabled) {
        double c = cos(g->block_yaw_rad), s = sin(g->block_yaw_rad);
        double dx = x - g->block_center_w[0], dy = y - g->block_center_w[1];
        double lx = c * dx + s * dy, ly = -s * dx + c * dy;
        if (fabs(lx) <= 0.5 * g->block_size_m[0] && fabs(ly) <= 0.5 * g->block_size_m[1]) {
            z = fmax(z, g->block_center_w[2] + 0.5 * g->block_size_m[2]);
        }
    }
    return z;
}

static double sole_clearance(const cbsim_ground_cfg_t *g, double R[CB_N_LINKS][9],
                             double o[CB_N_LINKS][3])
{
    double clear = INFINITY;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const cb_sole_desc_t *sd = &cb_soles[s];
        for (int ix = -1; ix <= 1; ix += 2) {
            for (int iy = -1; iy <= 1; iy += 2) {
                double pl[3] = {sd->center_m[0] + 0.5 * ix * sd->size_m[0],
                                sd->center_m[1] + 0.5 * iy * sd->size_m[1],
                                sd->center_m[2] - 0.5 * sd->size_m[2]};
                double pw[3];
                cb_m3_mul_v(R[sd->link], pl, pw);
                for (int i = 0; i < 3; ++i) {
                    pw[i] += o[sd->link][i];
                }
                clear = fmin(clear, pw[2] - terrain_height(g, pw[0], pw[1]));
            }
        }
    }
    return clear;
}

/* ---- contact parameters ------------------------------------------------------------------ */

void cbsim_mj_contact_params(const cbsim_config_t *cfg, double *timeconst, double *dampratio,
                             double *d, double *sink_m)
{
    /* a sole corner carrying M/8 on ODE's spring k, damper c */
    const double m8 = CB_TOTAL_MASS_KG / 8.0;
    const double w = sqrt(cfg->contact.stiffness_N_m / m8);
    const double z = cfg->contact.damping_N_s_m / (2.0 * sqrt(cfg->contact.stiffness_N_m * m8));
    /* CBSIM_MJ_CONTACT_TIMECONST (session 5; the default spring contact: set_spring_solref).
     * MuJoCo (docs "Solver parameters"): with solref = (timeconst, dampratio) a constraint
     * behaves as a spring-damper of natural frequency 1 / (timeconst dampratio) and damping
     * ratio dampratio in acceleration units, i.e. scaled by the effective mass the contact
     * sees: its force per depth is not k and depends on d (test_sim_mujoco, test_static_sink:
     * 0.22 mm sink at d = 0.9, 1.96 mm at 0.1). *sink_m is the ODE value the robot is placed
     * at (the spring contact settles there within a micrometre). */
    *dampratio = z > 0.0 ? z : 1e-3;
    *timeconst = 1.0 / (w * *dampratio);
    *d = cfg->mujoco.impedance;
    *sink_m = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 / (8.0 * cfg->contact.stiffness_N_m);
}

/* ---- model ------------------------------------------------------------------------------- */

static int is_sole_link(int link, int *sole)
{
    for (int s = 0; s < CB_N_SOLES; ++s) {
        if (cb_soles[s].link == link) {
            *sole = s;
            return 1;
        }
    }
    return 0;
}

static mjModel *load_model(const cbsim_config_t *cfg, char *err, int err_sz)
{
    size_t n = strlen(cb_mujoco_xml);
    char *xml = malloc(n + 1);
    if (xml == NULL) {
        return NULL;
    }
    memcpy(xml, cb_mujoco_xml, n + 1);
    if (cfg->mount == CBSIM_MOUNT_HUNG) { /* the pelvis welded to the world: no free joint */
        char *a = strstr(xml, "<!--FREE-->"), *b = strstr(xml, "<!--/FREE-->");
        if (a != NULL && b != NULL && b > a) {
            b += strlen("<!--/FREE-->");
            memmove(a, b, strlen(b) + 1);
        }
    }
    mjSpec *spec = mj_parseXMLString(xml, NULL, err, err_sz);
    free(xml);
    if (spec == NULL) {
        return NULL;
    }
    mjModel *m = mj_compile(spec, NULL);
    if (m == NULL) {
        snprintf(err, (size_t)err_sz, "%s", mjs_getError(spec));
    }
    mj_deleteSpec(spec);
    return m;
}

static void set_quat_axis(mjtNum q[4], double ax, double ay, double az, double angle)
{
    q[0] = cos(0.5 * angle);
    q[1] = ax * sin(0.5 * angle);
    q[2] = ay * sin(0.5 * angle);
    q[3] = az * sin(0.5 * angle);
}

static cb_status_t configure_model(struct cbsim_mj *p)
{
    mjModel *m = p->m;
    const cbsim_config_t *cfg = &p->cfg;
    m->opt.timestep = H_S;
    m->opt.gravity[0] = m->opt.gravity[1] = 0.0;
    m->opt.gravity[2] = -CB_GRAVITY_M_S2;
    m->opt.integrator = cfg->mujoco.integrator == 2   ? mjINT_IMPLICIT
                        : cfg->mujoco.integrator == 1 ? mjINT_IMPLICITFAST
                                                      : mjINT_EULER;
    m->opt.cone = cfg->mujoco.elliptic ? mjCONE_ELLIPTIC : mjCONE_PYRAMIDAL;
    m->opt.solver = mjSOL_NEWTON;
    m->opt.iterations = cfg->mujoco.iterations;
    m->opt.tolerance = cfg->mujoco.tolerance;
    m->opt.impratio = cfg->mujoco.impratio;
    m->opt.noslip_iterations = cfg->mujoco.noslip_iterations;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        p->bid[l] = mj_name2id(m, mjOBJ_BODY, cb_links[l].name);
        if (p->bid[l] < 0) {
            return CB_ERR_FAULT;
        }
    }
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        int j = mj_name2id(m, mjOBJ_JOINT, cb_joints[k].name);
        if (j < 0) {
            return CB_ERR_FAULT;
        }
        p->qadr[k] = m->jnt_qposadr[j];
        p->dadr[k] = m->jnt_dofadr[j];
        m->jnt_limited[j] = (mjtByte)(cfg->joint_limits != 0);
        m->jnt_solref[mjNREF * j] = cfg->mujoco.limit_timeconst_s;
        m->jnt_solref[mjNREF * j + 1] = 1.0;
    }
    /* the emulated robot's links: cb_links with the model error (cbsim.c init_links) */
    const cbsim_model_error_t *e = &cfg->model_error;
    p->total_mass = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        int b = p->bid[l];
        m->body_mass[b] = cb_links[l].mass_kg * e->mass_scale;
        for (int i = 0; i < 3; ++i) {
            m->body_ipos[3 * b + i] = cb_links[l].com_m[i] + e->com_offset_m[i];
            m->body_inertia[3 * b + i] *= e->mass_scale * e->inertia_scale;
        }
        p->link_mass[l] = m->body_mass[b];
        p->total_mass += m->body_mass[b];
    }
    /* geoms: robot links against the terrain only */
    p->geom_link = calloc((size_t)m->ngeom, sizeof(int));
    p->geom_sole = calloc((size_t)m->ngeom, sizeof(int));
    if (p->geom_link == NULL || p->geom_sole == NULL) {
        return CB_ERR_FAULT;
    }
    double tc, zr, d, sink;
    cbsim_mj_contact_params(cfg, &tc, &zr, &d, &sink);
    p->ground = mj_name2id(m, mjOBJ_GEOM, "ground");
    p->block = mj_name2id(m, mjOBJ_GEOM, "block");
    for (int g = 0; g < m->ngeom; ++g) {
        p->geom_link[g] = -1;
        p->geom_sole[g] = -1;
        int b = m->geom_bodyid[g];
        for (int l = 0; l < CB_N_LINKS; ++l) {
            if (p->bid[l] == b) {
                p->geom_link[g] = l;
            }
        }
        int l = p->geom_link[g], s = -1;
        if (l < 0) {
            continue;
        }
        int sole = is_sole_link(l, &s);
        if (sole) {
            p->geom_sole[g] = s;
        }
        m->geom_contype[g] = 0;
        m->geom_conaffinity[g] = (sole || cfg->contact.body_collision) ? 1 : 0;
        m->geom_friction[3 * g] = cfg->contact.mu;
        m->geom_friction[3 * g + 1] = 0.0;
        m->geom_friction[3 * g + 2] = 0.0;
        m->geom_solref[mjNREF * g] = tc;
        m->geom_solref[mjNREF * g + 1] = zr;
        m->geom_solimp[mjNIMP * g] = d;
        m->geom_solimp[mjNIMP * g + 1] = d;
        m->geom_solimp[mjNIMP * g + 2] = 0.001;
        m->geom_solimp[mjNIMP * g + 3] = 0.5;
        m->geom_solimp[mjNIMP * g + 4] = 2.0;
        /* a contact mixes both geoms' solref/solimp (solmix) unless one has the higher
         * priority: the robot's geoms win, so the contact has exactly these values and not
         * their mean with the terrain's MJCF defaults (0.02 s, 1; 0.9, 0.95) */
        m->geom_priority[g] = cfg->mujoco.ground_mix ? 0 : 1;
    }
    /* terrain: plane through the origin rising along +x; optional block */
    const cbsim_ground_cfg_t *gr = &cfg->ground;
    set_quat_axis(m->geom_quat + 4 * p->ground, 0, 1, 0, -gr->slope_rad);
    m->geom_friction[3 * p->ground] = cfg->contact.mu;
    m->geom_contype[p->block] = 0; /* compiled colliding, parked 100 m below: off unless used */
    if (gr->block_enabled) {
        m->geom_contype[p->block] = 1;
        for (int i = 0; i < 3; ++i) {
            m->geom_size[3 * p->block + i] = 0.5 * gr->block_size_m[i];
            m->geom_pos[3 * p->block + i] = gr->block_center_w[i];
        }
        set_quat_axis(m->geom_quat + 4 * p->block, 0, 0, 1, gr->block_yaw_rad);
        m->geom_rbound[p->block] = 0.5 * cb_v3_norm(gr->block_size_m);
        m->geom_aabb[6 * p->block + 3] = 0.5 * gr->block_size_m[0];
        m->geom_aabb[6 * p->block + 4] = 0.5 * gr->block_size_m[1];
        m->geom_aabb[6 * p->block + 5] = 0.5 * gr->block_size_m[2];
    }
    return CB_OK;
}

/* CBSIM_MJ_CONTACT_SPRING: the contact as ODE's corner spring k, damper c in N/m, N s/m.
 * MuJoCo (engine_core_constraint.c) with the direct solref (-S, -D) and a constant impedance
 * d: reference acceleration aref = -(S/d) r - (D/d) v, regularizer R = (1 - d)/d A with A the
 * contact's approximate inverse mass (mj_diagApprox: the body's body_invweight0[2 b], the
 * world adds 0), and the solved force f = (aref - a)/R = (S r + D v)/((1 - d) A) - a d/((1 - d)
 * A) for a constraint acceleration a. S = k (1 - d) A, D = c (1 - d) A therefore make the force
 * k r + c v whenever the contact point does not accelerate (standing: the ODE sink exactly) and
 * leave d only the weight d/((1 - d) A) of its rigid, acceleration-level part (d = 0.1: 0.34
 * kg on a foot, d = 0.9: 28 kg). Set after mj_setConst, which computes body_invweight0. */
static void set_spring_solref(struct cbsim_mj *p)
{
    mjModel *m = p->m;
    const cbsim_config_t *cfg = &p->cfg;
    const double d = cfg->mujoco.impedance;
    for (int g = 0; g < m->ngeom; ++g) {
        if (p->geom_link[g] < 0) {
            continue;
        }
        const double a = m->body_invweight0[2 * m->geom_bodyid[g]];
        m->geom_solref[mjNREF * g] = -cfg->contact.stiffness_N_m * (1.0 - d) * a;
        m->geom_solref[mjNREF * g + 1] = -cfg->contact.damping_N_s_m * (1.0 - d) * a;
    }
}

/* ---- state readout ----------------------------------------------------------------------- */

static void link_point_w(const struct cbsim_mj *p, int l, const double pl[3], double pw[3],
                         double vw[3])
{
    const mjData *d = p->d;
    int b = p->bid[l];
    double r[3];
    cb_m3_mul_v(d->xmat + 9 * b, pl, r);
    for (int i = 0; i < 3; ++i) {
        pw[i] = d->xpos[3 * b + i] + r[i];
    }
    if (vw != NULL) {
        mjtNum v6[6];
        mj_objectVelocity(p->m, d, mjOBJ_XBODY, b, v6, 0); /* (omega, v) at the frame origin */
        double wr[3];
        cb_v3_cross(v6, r, wr);
        for (int i = 0; i < 3; ++i) {
            vw[i] = v6[3 + i] + wr[i];
        }
    }
}

static void imu_state(const struct cbsim_mj *p, double pos[3], double vel[3])
{
    link_point_w(p, cb_frames[CB_F_IMU].link, cb_frames[CB_F_IMU].pos_m, pos, vel);
}

/* the contact forces that acted in the step just taken (after mj_step2) */
static void read_contacts(struct cbsim_mj *p)
{
    const mjModel *m = p->m;
    const mjData *d = p->d;
    p->n_con = 0;
    p->n_con_all = 0;
    for (int i = 0; i < d->ncon && p->n_con < MJ_MAX_CON; ++i) {
        const mjContact *c = &d->contact[i];
        if (c->exclude != 0 || c->efc_address < 0) {
            continue;
        }
        int g0 = c->geom[0], g1 = c->geom[1];
        int robot = p->geom_link[g1] >= 0 ? g1 : g0;
        int other = robot == g1 ? g0 : g1;
        double sgn = robot == g1 ? 1.0 : -1.0; /* the normal points from geom[0] to geom[1] */
        mjtNum f6[6];
        mj_contactForce(m, d, i, f6); /* contact frame: normal, tangent 1, tangent 2 */
        mj_con_t *r = &p->con[p->n_con++];
        double fw[3];
        cb_m3t_mul_v(c->frame, f6, fw); /* world force of geom[0] on geom[1] */
        for (int k = 0; k < 3; ++k) {
            r->pos[k] = c->pos[k];
            r->normal[k] = sgn * c->frame[k];
            r->force[k] = sgn * fw[k];
        }
        r->depth = -c->dist;
        r->geom = robot;
        r->terrain = other == p->block ? 1 : 0;
        p->n_con_all++;
    }
}

static void fill_truth(struct cbsim_mj *p)
{
    cbsim_truth_t *t = &p->truth;
    const cbsim_config_t *cfg = &p->cfg;
    const mjModel *m = p->m;
    const mjData *d = p->d;
    static const double zero3[3] = {0, 0, 0};
    memset(t, 0, sizeof *t);
    t->t_us = p->step * CB_JOINT_PERIOD_US;
    t->t_s = (double)t->t_us * 1e-6;
    int b0 = p->bid[0];
    link_point_w(p, 0, zero3, t->base_pos_w, t->base_vel_w);
    for (int i = 0; i < 4; ++i) {
        t->base_quat_w[i] = d->xquat[4 * b0 + i];
    }
    memcpy(t->base_R_w, d->xmat + 9 * b0, sizeof t->base_R_w);
    {
        mjtNum v6[6];
        mj_objectVelocity(m, d, mjOBJ_XBODY, b0, v6, 0);
        memcpy(t->base_omega_w, v6, sizeof t->base_omega_w);
    }
    cb_m3t_mul_v(t->base_R_w, t->base_omega_w, t->base_omega_b);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        t->q_rad[k] = d->qpos[p->qadr[k]];
        t->dq_rad_s[k] = d->qvel[p->dadr[k]];
        t->tau_Nm[k] = p->tau[k];
        if (p->hyd != NULL) {
            t->supply_flow_m3_s[k] = p->hyd_out[k].supply_flow_m3_s;
            t->hyd_power_W += p->hyd_out[k].supply_Pa * p->hyd_out[k].supply_flow_m3_s;
        }
    }
    t->max_joint_error_m = 0.0; /* generalized coordinates: joints cannot separate */
    double M = 0.0, ek = 0.0, ep = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        int b = p->bid[l];
        double mass = m->body_mass[b];
        mjtNum v6[6];
        mj_objectVelocity(m, d, mjOBJ_BODY, b, v6, 0); /* at the CoM, world axes */
        double wi[3];
        cb_m3t_mul_v(d->ximat + 9 * b, v6, wi); /* omega in the principal inertia frame */
        const mjtNum *I = m->body_inertia + 3 * b;
        M += mass;
        for (int i = 0; i < 3; ++i) {
            t->com_w[i] += mass * d->xipos[3 * b + i];
            t->com_vel_w[i] += mass * v6[3 + i];
        }
        ek += 0.5 * mass * (v6[3] * v6[3] + v6[4] * v6[4] + v6[5] * v6[5]) +
              0.5 * (I[0] * wi[0] * wi[0] + I[1] * wi[1] * wi[1] + I[2] * wi[2] * wi[2]);
        ep += mass * CB_GRAVITY_M_S2 * d->xipos[3 * b + 2];
    }
    for (int i = 0; i < 3; ++i) {
        t->com_w[i] /= M;
        t->com_vel_w[i] /= M;
    }
    t->energy_kin_J = ek;
    t->energy_pot_J = ep;

    /* contacts (same bookkeeping as cbsim.c) */
    double fz_sum = 0.0, cop_acc[3] = {0, 0, 0};
    double sole_fn[CB_N_SOLES] = {0}, sole_acc[CB_N_SOLES][3] = {{0}};
    double sole_mo[CB_N_SOLES][3] = {{0}};
    t->n_contacts = p->n_con_all;
    for (int c = 0; c < p->n_con; ++c) {
        const mj_con_t *r = &p->con[c];
        int link = p->geom_link[r->geom], s = p->geom_sole[r->geom];
        double fn =
            r->force[0] * r->normal[0] + r->force[1] * r->normal[1] + r->force[2] * r->normal[2];
        int corner = -1;
        for (int i = 0; i < 3; ++i) {
            t->total_contact_force_w[i] += r->force[i];
            cop_acc[i] += fn * r->pos[i];
        }
        fz_sum += fn;
        if (s >= 0) {
            double pl[3], dd[3], best = 0.03, mo[3], lo[3];
            for (int i = 0; i < 3; ++i) {
                t->sole_force_w[s][i] += r->force[i];
                sole_acc[s][i] += fn * r->pos[i];
            }
            sole_fn[s] += fn;
            cb_v3_cross(r->pos, r->force, mo);
            for (int i = 0; i < 3; ++i) {
                sole_mo[s][i] += mo[i];
            }
            link_point_w(p, link, zero3, lo, NULL);
            for (int i = 0; i < 3; ++i) {
                dd[i] = r->pos[i] - lo[i];
            }
            cb_m3t_mul_v(d->xmat + 9 * p->bid[link], dd, pl);
            for (int k = 0; k < CB_N_CONTACTS; ++k) {
                if (cb_contacts[k].link != link) {
                    continue;
                }
                double e[3] = {pl[0] - cb_contacts[k].pos_m[0], pl[1] - cb_contacts[k].pos_m[1],
                               pl[2] - cb_contacts[k].pos_m[2]};
                if (cb_v3_norm(e) < best) {
                    best = cb_v3_norm(e);
                    corner = k;
                }
            }
            if (corner >= 0) {
                t->corner_normal_force_N[corner] += fn;
            }
        }
        if (t->n_contact_rec < CBSIM_MAX_CONTACT_REC) {
            cbsim_contact_rec_t *rc = &t->contacts[t->n_contact_rec++];
            rc->link = link;
            rc->sole = s;
            rc->corner = corner;
            rc->terrain = r->terrain;
            for (int i = 0; i < 3; ++i) {
                rc->pos_w[i] = r->pos[i];
                rc->normal_w[i] = r->normal[i];
                rc->force_w[i] = r->force[i];
            }
            rc->depth_m = r->depth;
        }
    }
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        link_point_w(p, cb_contacts[k].link, cb_contacts[k].pos_m, t->corner_pos_w[k], NULL);
    }
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const cb_sole_desc_t *sd = &cb_soles[s];
        double pl[3] = {sd->center_m[0], sd->center_m[1], sd->center_m[2] - 0.5 * sd->size_m[2]};
        const double *Rs = d->xmat + 9 * p->bid[sd->link];
        link_point_w(p, sd->link, pl, t->sole_center_w[s], NULL);
        t->sole_x_w[s][0] = Rs[0];
        t->sole_x_w[s][1] = Rs[3];
        t->sole_x_w[s][2] = Rs[6];
        double cxf[3], mc[3];
        cb_v3_cross(t->sole_center_w[s], t->sole_force_w[s], cxf);
        for (int i = 0; i < 3; ++i) {
            mc[i] = sole_mo[s][i] - cxf[i];
        }
        cb_m3t_mul_v(Rs, t->sole_force_w[s], t->sole_ft_force_s_N[s]);
        cb_m3t_mul_v(Rs, mc, t->sole_ft_moment_s_Nm[s]);
    }
    for (int s = 0; s < CB_N_SOLES; ++s) {
        t->sole_in_contact[s] = sole_fn[s] > 0.0;
        for (int i = 0; i < 3 && sole_fn[s] > 0.0; ++i) {
            t->sole_cop_w[s][i] = sole_acc[s][i] / sole_fn[s];
        }
    }
    for (int i = 0; i < 3 && fz_sum > 0.0; ++i) {
        t->cop_w[i] = cop_acc[i] / fz_sum;
    }
    for (int i = 0; i < cfg->n_pushes; ++i) {
        for (int k = 0; k < 3; ++k) {
            t->push_force_w[i][k] = p->push_f[i][k];
            t->push_point_w[i][k] = p->push_p[i][k];
            t->ext_force_w[k] += p->push_f[i][k];
        }
    }
    for (int i = 0; i < cfg->n_hands; ++i) {
        for (int k = 0; k < 3; ++k) {
            t->hand_force_w[i][k] = p->hand_f[i][k];
            t->hand_point_w[i][k] = p->hand_p[i][k];
            t->hand_target_w[i][k] = p->hand_t[i][k];
            t->ext_force_w[k] += p->hand_f[i][k];
        }
    }
    memcpy(t->hanger_force_w, p->hanger_f_w, sizeof t->hanger_force_w);
    if (!p->fallen) {
        double hz = t->base_pos_w[2] - plane_height(&cfg->ground, t->base_pos_w[0]);
        int32_t reason = 0, link = -1;
        if (cfg->mount == CBSIM_MOUNT_STANDING && hz < cfg->fall_pelvis_height_m) {
            reason = 1;
        }
        for (int c = 0; c < p->n_con && reason == 0; ++c) {
            if (p->geom_sole[p->con[c].geom] < 0) {
                reason = 2;
                link = p->geom_link[p->con[c].geom];
            }
        }
        if (reason != 0) {
            p->fallen = 1;
            p->fall_reason = reason;
            p->fall_link = link;
            p->fall_t_s = t->t_s;
        }
    }
    t->fallen = p->fallen;
    t->fall_reason = p->fall_reason;
    t->fall_link = p->fall_link;
    t->fall_t_s = p->fall_t_s;
    t->mount = (int32_t)cfg->mount;
}

/* identical to cbsim.c fill_sensors: the same model, noise draws in the same order */
static void fill_sensors(struct cbsim_mj *p)
{
    cbsim_sensors_t *s = &p->sens;
    const cbsim_sensor_cfg_t *sc = &p->cfg.sensors;
    const cbsim_truth_t *t = &p->truth;
    s->t_us = t->t_us;
    double res = sc->encoder_bits > 0 ? 2.0 * M_PI / ldexp(1.0, sc->encoder_bits) : 0.0;
    int hyd = p->cfg.actuation == CBSIM_ACT_VALVE;
    s->rod_force_valid = 1;
    s->pressures_valid = hyd;
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        s->q_rad[k] = quantise(t->q_rad[k], res);
        double f = 0.0;
        if (hyd) {
            f = p->hyd_out[k].sensor_force_N;
            s->p_a_Pa[k] = p->hyd_out[k].p_a_Pa;
            s->p_b_Pa[k] = p->hyd_out[k].p_b_Pa;
        } else {
            s->p_a_Pa[k] = s->p_b_Pa[k] = 0.0;
            if (cbsim_hyd_sensor_force(k, t->q_rad[k], p->tau[k], &f) != 0) {
                s->rod_force_valid = 0;
                f = 0.0;
            }
        }
        if (sc->load_cell_noise_N > 0.0) {
            f += sc->load_cell_noise_N * rng_gauss(&p->rng);
        }
        s->rod_force_N[k] = s->rod_force_valid ? f : 0.0;
        if (hyd && sc->pressure_noise_Pa > 0.0) {
            s->p_a_Pa[k] += sc->pressure_noise_Pa * rng_gauss(&p->rng);
            s->p_b_Pa[k] += sc->pressure_noise_Pa * rng_gauss(&p->rng);
        }
    }
    double sf_w[3] = {p->imu_acc_w[0], p->imu_acc_w[1], p->imu_acc_w[2] + CB_GRAVITY_M_S2};
    double sf_b[3];
    cb_m3t_mul_v(t->base_R_w, sf_w, sf_b);
    for (int i = 0; i < 3; ++i) {
        double g = t->base_omega_b[i] + sc->gyro_bias_rad_s[i];
        double a = sf_b[i] + sc->acc_bias_m_s2[i];
        if (sc->gyro_noise_rad_s > 0.0) {
            g += sc->gyro_noise_rad_s * rng_gauss(&p->rng);
        }
        if (sc->acc_noise_m_s2 > 0.0) {
            a += sc->acc_noise_m_s2 * rng_gauss(&p->rng);
        }
        s->gyro_b[i] = quantise(g, sc->gyro_resolution_rad_s);
        s->acc_b[i] = quantise(a, sc->acc_resolution_m_s2);
    }
}

/* ---- init / destroy ---------------------------------------------------------------------- */

static char s_mj_err[512];
static void on_mj_warning(const char *msg)
{
    fprintf(stderr, "cbsim(mujoco): warning: %s\n", msg);
}

/* MuJoCo's fatal errors (a bad model): say so on stderr instead of MuJoCo's default, which
 * also writes MUJOCO_LOG.TXT into the working directory; the process ends (exit code 4, the
 * emulator's "emulator error"). */
static void on_mj_error(const char *msg)
{
    fprintf(stderr, "cbsim(mujoco): fatal MuJoCo error: %s\n", msg);
    exit(4);
}

cb_status_t cbsim_mj_init(cbsim_t *sim, const cbsim_config_t *cfg)
{
    if (!(cfg->mujoco.iterations >= 1 && cfg->mujoco.iterations <= 1000) ||
        !(cfg->mujoco.tolerance >= 0.0 && cfg->mujoco.tolerance < 1.0) ||
        !(cfg->mujoco.impedance >= 0.1 && cfg->mujoco.impedance <= 0.9999) ||
        !(cfg->mujoco.impratio >= 0.01 && cfg->mujoco.impratio <= 1000.0) ||
        cfg->mujoco.noslip_iterations < 0 || cfg->mujoco.noslip_iterations > 1000 ||
        !(cfg->mujoco.limit_timeconst_s >= 2.0 * H_S && cfg->mujoco.limit_timeconst_s <= 1.0) ||
        cfg->mujoco.integrator < 0 || cfg->mujoco.integrator > 2 ||
        (cfg->mujoco.contact_model != CBSIM_MJ_CONTACT_SPRING &&
         cfg->mujoco.contact_model != CBSIM_MJ_CONTACT_TIMECONST) ||
        (cfg->mujoco.ground_mix != 0 && cfg->mujoco.contact_model != CBSIM_MJ_CONTACT_TIMECONST)) {
        return CB_ERR_RANGE;
    }
    if (mju_user_warning == NULL) {
        mju_user_warning = on_mj_warning;
    }
    if (mju_user_error == NULL) {
        mju_user_error = on_mj_error;
    }
    struct cbsim_mj *p = calloc(1, sizeof *p);
    if (p == NULL) {
        return CB_ERR_FAULT;
    }
    p->cfg = *cfg;
    p->fall_link = -1;
    p->rng = cfg->seed ^ 0x6362736d5f726e67ULL;
    sim->mj = p;
    p->m = load_model(cfg, s_mj_err, (int)sizeof s_mj_err);
    if (p->m == NULL) {
        fprintf(stderr, "cbsim(mujoco): model: %s\n", s_mj_err);
        cbsim_mj_destroy(sim);
        return CB_ERR_FAULT;
    }
    if (configure_model(p) != CB_OK || (p->d = mj_makeData(p->m)) == NULL) {
        cbsim_mj_destroy(sim);
        return CB_ERR_FAULT;
    }
    mjModel *m = p->m;
    mjData *d = p->d;
    mj_setConst(m, d); /* masses / inertias changed: subtree masses, invweights */
    if (cfg->mujoco.contact_model == CBSIM_MJ_CONTACT_SPRING) {
        set_spring_solref(p);
    }

    /* initial posture, placed on (or hung above) the terrain as in cbsim.c */
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double q0[CB_N_JOINTS];
    memcpy(q0, cfg->q0_rad, sizeof q0);
    double sl = cfg->ground.slope_rad;
    if (cfg->adapt_ankles_to_slope) {
        q0[CB_J_R_ANKLE_FLEX] -= sl;
        q0[CB_J_L_ANKLE_FLEX] -= sl;
    }
    double R[CB_N_LINKS][9], o[CB_N_LINKS][3];
    double base[3] = {cfg->base_xy_w[0], cfg->base_xy_w[1], 0.0};
    link_frames(q0, I3, base, R, o);
    double lift;
    if (cfg->mount == CBSIM_MOUNT_HUNG) {
        lift = cfg->hang_clearance_m - sole_clearance(&cfg->ground, R, o);
    } else {
        double tc, zr, dd, sink;
        cbsim_mj_contact_params(cfg, &tc, &zr, &dd, &sink);
        lift = cfg->drop_height_m - sink - sole_clearance(&cfg->ground, R, o);
    }
    base[2] = lift;
    int b0 = p->bid[0];
    if (cfg->mount == CBSIM_MOUNT_HUNG) {
        for (int i = 0; i < 3; ++i) {
            m->body_pos[3 * b0 + i] = base[i];
        }
    } else {
        int fj = m->body_jntadr[b0];
        int a = m->jnt_qposadr[fj];
        for (int i = 0; i < 3; ++i) {
            d->qpos[a + i] = base[i];
        }
        d->qpos[a + 3] = 1.0;
        d->qpos[a + 4] = d->qpos[a + 5] = d->qpos[a + 6] = 0.0;
    }
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        d->qpos[p->qadr[k]] = q0[k];
    }
    mj_step1(m, d); /* kinematics, velocities and contacts at t = 0 */

    if (cfg->actuation == CBSIM_ACT_VALVE) {
        p->hyd = cbsim_hyd_create(q0);
        if (p->hyd != NULL && cbsim_hyd_set_model(p->hyd, cfg->model_error.supply_Pa,
                                                  cfg->model_error.valve_bandwidth_scale) != 0) {
            cbsim_hyd_free(p->hyd);
            p->hyd = NULL;
        }
        if (p->hyd == NULL) {
            cbsim_mj_destroy(sim);
            return CB_ERR_FAULT;
        }
        p->supply_Pa = cbsim_hyd_nominal_supply_Pa();
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            p->vfault[k].leak_scale = 1.0;
        }
    }
    double pos[3];
    imu_state(p, pos, p->imu_vel_prev_w);
    for (int i = 0; i < cfg->n_hands; ++i) {
        const cbsim_hand_t *h = &cfg->hands[i];
        if (h->center_is_relative) {
            link_point_w(p, h->link, h->point_l, p->hand_center_w[i], NULL);
        } else {
            memcpy(p->hand_center_w[i], h->center_w, sizeof p->hand_center_w[i]);
        }
    }
    fill_truth(p);
    for (int i = 0; i < 3; ++i) {
        p->mom_prev_w[i] = p->total_mass * p->truth.com_vel_w[i];
    }
    fill_sensors(p);
    return CB_OK;
}

void cbsim_mj_destroy(cbsim_t *sim)
{
    if (sim == NULL || sim->mj == NULL) {
        return;
    }
    struct cbsim_mj *p = sim->mj;
    cbsim_hyd_free(p->hyd);
    if (p->d != NULL) {
        mj_deleteData(p->d);
    }
    if (p->m != NULL) {
        mj_deleteModel(p->m);
    }
    free(p->geom_link);
    free(p->geom_sole);
    free(p);
    sim->mj = NULL;
}

const char *cbsim_mj_version(void)
{
    return mj_versionString();
}

/* ---- hydraulic faults (as cbsim.c) -------------------------------------------------------- */

static cb_status_t apply_hyd_fault(struct cbsim_mj *p, int j)
{
    const cbsim_valve_fault_t *v = &p->vfault[j];
    return cbsim_hyd_set_fault(p->hyd, j, p->supply_Pa, v->null_shift_frac, v->spool_stuck,
                               v->leak_scale) == 0
               ? CB_OK
               : CB_ERR_ARG;
}

cb_status_t cbsim_mj_set_supply_Pa(cbsim_t *sim, double supply_Pa)
{
    struct cbsim_mj *p = sim->mj;
    if (!isfinite(supply_Pa)) {
        return CB_ERR_ARG;
    }
    if (p->cfg.actuation != CBSIM_ACT_VALVE || p->hyd == NULL) {
        return CB_ERR_STATE;
    }
    p->supply_Pa = supply_Pa;
    cb_status_t st = CB_OK;
    for (int j = 0; j < CB_N_JOINTS && st == CB_OK; ++j) {
        st = apply_hyd_fault(p, j);
    }
    return st;
}

double cbsim_mj_supply_Pa(const cbsim_t *sim)
{
    return sim->mj->supply_Pa;
}

cb_status_t cbsim_mj_set_valve_fault(cbsim_t *sim, int joint, const cbsim_valve_fault_t *f)
{
    struct cbsim_mj *p = sim->mj;
    if (joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    if (p->cfg.actuation != CBSIM_ACT_VALVE || p->hyd == NULL) {
        return CB_ERR_STATE;
    }
    const cbsim_valve_fault_t none = {0.0, 0, 1.0};
    p->vfault[joint] = f != NULL ? *f : none;
    return apply_hyd_fault(p, joint);
}

/* ---- step -------------------------------------------------------------------------------- */

static void add_force_at(struct cbsim_mj *p, int link, const double f[3], const double x[3])
{
    int b = p->bid[link];
    mjtNum *xf = p->d->xfrc_applied + 6 * b; /* force, torque about the body CoM */
    double r[3] = {x[0] - p->d->xipos[3 * b], x[1] - p->d->xipos[3 * b + 1],
                   x[2] - p->d->xipos[3 * b + 2]};
    double tq[3];
    cb_v3_cross(r, f, tq);
    for (int i = 0; i < 3; ++i) {
        xf[i] += f[i];
        xf[3 + i] += tq[i];
    }
}

/* pushes and hands at time t (the same forces as cbsim.c apply_external) */
static void apply_external(struct cbsim_mj *p, double t)
{
    const cbsim_config_t *cfg = &p->cfg;
    memset(p->d->xfrc_applied, 0, sizeof(mjtNum) * 6 * (size_t)p->m->nbody);
    for (int i = 0; i < cfg->n_pushes; ++i) {
        const cbsim_push_t *u = &cfg->pushes[i];
        double s = 0.0;
        if (t >= u->t_start_s && t < u->t_start_s + u->duration_s) {
            s = u->profile == CBSIM_PROFILE_HALF_SINE
                    ? sin(M_PI * (t - u->t_start_s) / u->duration_s)
                    : 1.0;
        }
        link_point_w(p, u->link, u->point_l, p->push_p[i], NULL);
        for (int k = 0; k < 3; ++k) {
            p->push_f[i][k] = s * u->force_w[k];
        }
        if (s != 0.0) {
            add_force_at(p, u->link, p->push_f[i], p->push_p[i]);
        }
    }
    for (int i = 0; i < cfg->n_hands; ++i) {
        const cbsim_hand_t *h = &cfg->hands[i];
        double x[3], v[3];
        link_point_w(p, h->link, h->point_l, x, v);
        memcpy(p->hand_p[i], x, sizeof x);
        double tau = t - h->t_start_s;
        double w = 2.0 * M_PI * h->freq_hz;
        int active = t >= h->t_start_s && t < h->t_stop_s;
        double f[3], n2 = 0.0;
        if (h->push_only && active && !p->hand_started[i]) {
            p->hand_started[i] = 1;
            memcpy(p->hand_center_w[i], x, sizeof x);
        }
        for (int k = 0; k < 3; ++k) {
            double tgt = p->hand_center_w[i][k] + h->velocity_w[k] * fmax(tau, 0.0) +
                         h->amplitude_w[k] * sin(w * fmax(tau, 0.0) + h->phase_rad);
            double dtgt = h->velocity_w[k] + h->amplitude_w[k] * w * cos(w * tau + h->phase_rad);
            p->hand_t[i][k] = tgt;
            f[k] =
                active ? h->stiffness_N_m * (tgt - x[k]) + h->damping_N_s_m * (dtgt - v[k]) : 0.0;
            n2 += f[k] * f[k];
        }
        if (h->push_only) {
            double u[3], nu = 0.0, fu = 0.0;
            for (int k = 0; k < 3; ++k) {
                u[k] = h->amplitude_w[k] + h->velocity_w[k];
                nu += u[k] * u[k];
            }
            nu = sqrt(nu);
            for (int k = 0; k < 3; ++k) {
                u[k] = nu > 0.0 ? u[k] / nu : 0.0;
                fu += f[k] * u[k];
            }
            fu = fmax(fu, 0.0);
            n2 = fu * fu;
            for (int k = 0; k < 3; ++k) {
                f[k] = fu * u[k];
            }
        }
        if (h->max_force_N > 0.0 && n2 > h->max_force_N * h->max_force_N) {
            double s = h->max_force_N / sqrt(n2);
            for (int k = 0; k < 3; ++k) {
                f[k] *= s;
            }
        }
        memcpy(p->hand_f[i], f, sizeof f);
        if (active) {
            add_force_at(p, h->link, f, x);
        }
    }
}

static int finite_arr(const double *v, int n)
{
    for (int i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

cb_status_t cbsim_mj_step(cbsim_t *sim, const cbsim_actuation_t *in, cbsim_sensors_t *sens,
                          cbsim_truth_t *truth)
{
    struct cbsim_mj *p = sim->mj;
    const cbsim_config_t *cfg = &p->cfg;
    mjModel *m = p->m;
    mjData *d = p->d;
    int prof = cfg->profile;
    int valve = cfg->actuation == CBSIM_ACT_VALVE;
    if (!finite_arr(valve ? in->valve_current_A : in->tau_Nm, CB_N_JOINTS)) {
        return CB_ERR_NAN;
    }
    double t = (double)(p->step * CB_JOINT_PERIOD_US) * 1e-6;
    double t0 = prof ? now_s() : 0.0, t1, t2, t3, t4;
    if (valve) {
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            cbsim_hyd_step(p->hyd, k, H_S, in->valve_current_A[k], d->qpos[p->qadr[k]],
                           d->qvel[p->dadr[k]], &p->hyd_out[k]);
            p->tau[k] = p->hyd_out[k].tau_Nm;
        }
    } else {
        memcpy(p->tau, in->tau_Nm, sizeof p->tau);
    }
    t1 = prof ? now_s() : 0.0;
    memset(d->qfrc_applied, 0, sizeof(mjtNum) * (size_t)m->nv);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        d->qfrc_applied[p->dadr[k]] = p->tau[k];
    }
    apply_external(p, t);
    t2 = prof ? now_s() : 0.0;
    mj_step2(m, d); /* constraint forces of the contacts at t, integration to t + h */
    read_contacts(p);
    p->step++;
    t3 = prof ? now_s() : 0.0;
    mj_step1(m, d); /* kinematics, velocities, collisions at t + h */
    t4 = prof ? now_s() : 0.0;

    double pos[3], vel[3];
    imu_state(p, pos, vel);
    for (int i = 0; i < 3; ++i) {
        p->imu_acc_w[i] = (vel[i] - p->imu_vel_prev_w[i]) / H_S;
        p->imu_vel_prev_w[i] = vel[i];
    }
    fill_truth(p);
    if (cfg->mount == CBSIM_MOUNT_HUNG) {
        /* the fixture's force from the momentum balance of the step:
         * dP/h = F_hanger + F_contact + F_ext - M g */
        for (int i = 0; i < 3; ++i) {
            double mom = p->total_mass * p->truth.com_vel_w[i];
            p->hanger_f_w[i] = (mom - p->mom_prev_w[i]) / H_S - p->truth.total_contact_force_w[i] -
                               p->truth.ext_force_w[i] +
                               (i == 2 ? p->total_mass * CB_GRAVITY_M_S2 : 0.0);
            p->mom_prev_w[i] = mom;
        }
        memcpy(p->truth.hanger_force_w, p->hanger_f_w, sizeof p->hanger_f_w);
    }
    fill_sensors(p);
    if (sens != NULL) {
        *sens = p->sens;
    }
    if (truth != NULL) {
        *truth = p->truth;
    }
    if (prof) {
        double t5 = now_s();
        p->prof.steps++;
        p->prof.hydraulics_s += t1 - t0;
        p->prof.ode_step_s += t3 - t2;  /* MuJoCo: constraint solve + integration */
        p->prof.collision_s += t4 - t3; /* MuJoCo: kinematics + collision + constraints */
        p->prof.other_s += (t2 - t1) + (t5 - t4);
    }
    if (d->warning[mjWARN_BADQACC].number > 0 || !finite_arr(p->truth.base_pos_w, 3) ||
        !finite_arr(p->truth.q_rad, CB_N_JOINTS)) {
        return CB_ERR_NAN;
    }
    return CB_OK;
}

cb_status_t cbsim_mj_observe(const cbsim_t *sim, cbsim_sensors_t *sens, cbsim_truth_t *truth)
{
    if (sens != NULL) {
        *sens = sim->mj->sens;
    }
    if (truth != NULL) {
        *truth = sim->mj->truth;
    }
    return CB_OK;
}

cb_status_t cbsim_mj_get_profile(const cbsim_t *sim, cbsim_profile_t *prof)
{
    *prof = sim->mj->prof;
    return CB_OK;
}

cb_status_t cbsim_mj_add_push(cbsim_t *sim, const cbsim_push_t *push, int *slot)
{
    struct cbsim_mj *p = sim->mj;
    if (push->link < 0 || push->link >= CB_N_LINKS || !(push->duration_s > 0.0) ||
        !(push->t_start_s >= 0.0) || !finite_arr(push->force_w, 3) ||
        !finite_arr(push->point_l, 3) ||
        (push->profile != CBSIM_PROFILE_STEP && push->profile != CBSIM_PROFILE_HALF_SINE)) {
        return CB_ERR_ARG;
    }
    const double now = (double)(p->step * CB_JOINT_PERIOD_US) * 1e-6;
    int k = -1;
    if (p->cfg.n_pushes < CBSIM_MAX_PUSHES) {
        k = p->cfg.n_pushes++;
    } else {
        for (int i = 0; i < CBSIM_MAX_PUSHES && k < 0; ++i) {
            const cbsim_push_t *u = &p->cfg.pushes[i];
            if (now >= u->t_start_s + u->duration_s) {
                k = i;
            }
        }
        if (k < 0) {
            return CB_ERR_RANGE;
        }
    }
    p->cfg.pushes[k] = *push;
    if (p->cfg.pushes[k].t_start_s < now) {
        p->cfg.pushes[k].t_start_s = now;
    }
    if (slot != NULL) {
        *slot = k;
    }
    return CB_OK;
}

/* cbsim: the CB robot in ODE 0.16, built from the generated model tables (see cbsim.h and
 * docs/emulator.md). */
#include "cbsim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <ode/ode.h>

#include "cbsim_hyd.h"
#include "cbsim_mj.h"
#include "math/cb_math3.h"
#include "cbsim_phys.h"

#define H_S CB_JOINT_DT_S
#define MAX_GEOMS 64
#define MAX_CONTACT_JOINTS 192

_Static_assert(sizeof(cbsim_contact_rec_t) == 4 * 4 + 10 * 8, "contact record has padding");
_Static_assert(sizeof(cbsim_sensors_t) == 8 + 8 + 8 * (4 * CB_N_JOINTS + 6),
               "sensors have padding");

typedef struct {
    dGeomID g;
    int link;
    int sole; /* -1 for body capsules */
} robot_geom_t;

struct cbsim_priv {
    cbsim_config_t cfg;
    /* the emulated robot's links: cb_links with cfg.model_error applied (init_links) */
    double link_mass[CB_N_LINKS];
    double link_com[CB_N_LINKS][3];
    double link_I[CB_N_LINKS][6];
    dWorldID world;
    dJointGroupID contact_group;
    dBodyID body[CB_N_LINKS];
    dJointID joint[CB_N_JOINTS];
    dJointID hanger;
    dJointFeedback hanger_fb;
    dGeomID plane;
    dGeomID block;
    int n_geoms;
    robot_geom_t geoms[MAX_GEOMS];
    /* contacts of the current step */
    int n_contacts;
    dContact contact[MAX_CONTACT_JOINTS];
    dJointFeedback contact_fb[MAX_CONTACT_JOINTS];
    int contact_geom[MAX_CONTACT_JOINTS];
    int contact_terrain[MAX_CONTACT_JOINTS];
    dSurfaceParameters surface;
    unsigned long ode_seed;
    uint64_t rng;
    int64_t step;
    double tau[CB_N_JOINTS];
    cbsim_hyd_out_t hyd_out[CB_N_JOINTS];
    cbsim_hydbank_t *hyd;
    double supply_Pa;                        /* in effect (fault injection may lower it) */
    cbsim_valve_fault_t vfault[CB_N_JOINTS]; /* fault injection */
    double imu_vel_prev_w[3];
    double imu_acc_w[3];
    double hand_center_w[CBSIM_MAX_HANDS][3];
    int hand_started[CBSIM_MAX_HANDS]; /* push_only hands: centre taken at t_start */
    double push_f[CBSIM_MAX_PUSHES][3], push_p[CBSIM_MAX_PUSHES][3];
    double hand_f[CBSIM_MAX_HANDS][3], hand_p[CBSIM_MAX_HANDS][3], hand_t[CBSIM_MAX_HANDS][3];
    int32_t fallen, fall_reason, fall_link;
    double fall_t_s;
    cbsim_sensors_t sens;
    cbsim_truth_t truth;
    cbsim_profile_t prof;
};

/* ---- small maths (vectors, 3x3, rotations: firmware/math/cb_math3.h) ---------------------- */

static void to_dmat(const double r[9], dMatrix3 m)
{
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            m[4 * i + j] = r[3 * i + j];
        }
        m[4 * i + 3] = 0.0;
    }
}

static void from_dmat(const dReal *m, double r[9])
{
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            r[3 * i + j] = m[4 * i + j];
        }
    }
}

/* ---- deterministic noise: splitmix64 + Box-Muller ----------------------------------------- */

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

/* ---- forward kinematics of the tables ------------------------------------------------------ */

/* Link frames (rotation row-major, origin) for posture q with the pelvis at (R0, p0). */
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

/* ---- terrain ----------------------------------------------------------------------------- */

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
            double top = g->block_center_w[2] + 0.5 * g->block_size_m[2];
            z = fmax(z, top);
        }
    }
    return z;
}

/* ---- config ------------------------------------------------------------------------------ */

void cbsim_config_default(cbsim_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->model_error.mass_scale = 1.0; /* the nominal robot */
    cfg->model_error.inertia_scale = 1.0;
    cfg->model_error.valve_bandwidth_scale = 1.0;
    cfg->mount = CBSIM_MOUNT_STANDING;
    cfg->actuation = CBSIM_ACT_TORQUE;
    cfg->q0_rad[CB_J_R_HIP_FLEX] = -0.25;
    cfg->q0_rad[CB_J_R_KNEE] = 0.5;
    cfg->q0_rad[CB_J_R_ANKLE_FLEX] = -0.25;
    cfg->q0_rad[CB_J_L_HIP_FLEX] = -0.25;
    cfg->q0_rad[CB_J_L_KNEE] = 0.5;
    cfg->q0_rad[CB_J_L_ANKLE_FLEX] = -0.25;
    /* arms slightly bent so the elbows sit off their stop (elbow range is [-2, 0]) */
    cfg->q0_rad[CB_J_R_ELBOW] = -0.3;
    cfg->q0_rad[CB_J_L_ELBOW] = -0.3;
    cfg->hang_clearance_m = 0.10;
    cfg->adapt_ankles_to_slope = 1;
    cfg->joint_limits = 1;
    cfg->limit_stiffness_Nm_rad = 2.0e4;
    cfg->limit_damping_Nm_s_rad = 200.0;
    /* recommended settings, measured in docs/emulator.md */
    cfg->contact.stiffness_N_m = 2.0e5;
    cfg->contact.damping_N_s_m = 2.0e3;
    cfg->contact.mu = 0.8;
    cfg->contact.sole_geom = CBSIM_SOLE_BOX;
    cfg->contact.sphere_radius_m = 0.005;
    cfg->contact.max_contacts_per_pair = 4;
    cfg->contact.body_collision = 1;
    cfg->stepper.kind = CBSIM_STEPPER_QUICK;
    cfg->stepper.iterations = 20;
    cfg->stepper.sor_w = 1.3;
    cfg->stepper.global_cfm = 1e-10;
    cfg->stepper.global_erp = 0.2;
    cfg->sensors.encoder_bits = 17;
    cfg->seed = 1;
    cfg->fall_pelvis_height_m = 0.45;
    cfg->engine = CBSIM_ENGINE_ODE;
    /* MuJoCo backend (docs/cross_sim.md "Contact"): Newton, elliptic cones, each contact ODE's
     * corner spring (cfg->contact, N/m) as a direct solref, impedance 0.1: the force is the
     * spring's, the rigid acceleration-level part small (0.9 fails push_back's quality bounds) */
    cfg->mujoco.iterations = 50;
    cfg->mujoco.tolerance = 1e-10;
    cfg->mujoco.elliptic = 1;
    cfg->mujoco.impedance = 0.1;
    cfg->mujoco.contact_model = CBSIM_MJ_CONTACT_SPRING;
    cfg->mujoco.ground_mix = 0;
    cfg->mujoco.impratio = 1.0;
    cfg->mujoco.noslip_iterations = 0;
    cfg->mujoco.limit_timeconst_s = 0.004;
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

static cb_status_t validate(const cbsim_config_t *c)
{
    if (c->mount != CBSIM_MOUNT_STANDING && c->mount != CBSIM_MOUNT_HUNG) {
        return CB_ERR_ARG;
    }
    if (c->engine != CBSIM_ENGINE_ODE && c->engine != CBSIM_ENGINE_MUJOCO) {
        return CB_ERR_ARG;
    }
    const cbsim_model_error_t *e = &c->model_error;
    if (!(e->mass_scale >= 0.5 && e->mass_scale <= 2.0) ||
        !(e->inertia_scale >= 0.2 && e->inertia_scale <= 5.0) || !finite_arr(e->com_offset_m, 3) ||
        fabs(e->com_offset_m[0]) > 0.2 || fabs(e->com_offset_m[1]) > 0.2 ||
        fabs(e->com_offset_m[2]) > 0.2 ||
        !(e->valve_bandwidth_scale >= 0.1 && e->valve_bandwidth_scale <= 10.0) ||
        !(e->supply_Pa == 0.0 || (e->supply_Pa >= 1e6 && e->supply_Pa <= 40e6))) {
        return CB_ERR_RANGE;
    }
    if (c->actuation != CBSIM_ACT_TORQUE && c->actuation != CBSIM_ACT_VALVE) {
        return CB_ERR_ARG;
    }
    if (!finite_arr(c->q0_rad, CB_N_JOINTS) || !(c->contact.stiffness_N_m > 0.0) ||
        !(c->contact.damping_N_s_m >= 0.0) || !(c->contact.mu >= 0.0) ||
        !(c->contact.max_contacts_per_pair >= 1) || c->contact.max_contacts_per_pair > 16 ||
        !(c->limit_stiffness_Nm_rad > 0.0) || !(c->limit_damping_Nm_s_rad >= 0.0) ||
        !(c->stepper.iterations >= 1) || !(c->stepper.sor_w > 0.0) ||
        !(c->stepper.global_cfm >= 0.0) || !(c->stepper.global_erp >= 0.0) ||
        !(c->stepper.global_erp <= 1.0) || !(c->drop_height_m >= 0.0) ||
        !(fabs(c->ground.slope_rad) < 0.6) || c->sensors.encoder_bits < 0 ||
        c->sensors.encoder_bits > 40) {
        return CB_ERR_RANGE;
    }
    if (c->contact.sole_geom == CBSIM_SOLE_SPHERES && !(c->contact.sphere_radius_m > 0.0)) {
        return CB_ERR_RANGE;
    }
    if (c->n_pushes < 0 || c->n_pushes > CBSIM_MAX_PUSHES || c->n_hands < 0 ||
        c->n_hands > CBSIM_MAX_HANDS) {
        return CB_ERR_ARG;
    }
    for (int i = 0; i < c->n_pushes; ++i) {
        const cbsim_push_t *p = &c->pushes[i];
        if (p->link < 0 || p->link >= CB_N_LINKS || !(p->duration_s >= 0.0) ||
            !finite_arr(p->force_w, 3) || !finite_arr(p->point_l, 3)) {
            return CB_ERR_ARG;
        }
    }
    for (int i = 0; i < c->n_hands; ++i) {
        const cbsim_hand_t *h = &c->hands[i];
        if (h->link < 0 || h->link >= CB_N_LINKS || !(h->stiffness_N_m >= 0.0) ||
            !(h->damping_N_s_m >= 0.0) || !(h->max_force_N >= 0.0)) {
            return CB_ERR_ARG;
        }
    }
    return CB_OK;
}

/* ---- world building ---------------------------------------------------------------------- */

static int is_sole_link(int link)
{
    for (int s = 0; s < CB_N_SOLES; ++s) {
        if (cb_soles[s].link == link) {
            return 1;
        }
    }
    return 0;
}

/* The true links of the emulated robot: the model's, with the configured model error. */
static void init_links(struct cbsim_priv *p)
{
    const cbsim_model_error_t *e = &p->cfg.model_error;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        p->link_mass[l] = cb_links[l].mass_kg * e->mass_scale;
        for (int i = 0; i < 3; ++i) {
            p->link_com[l][i] = cb_links[l].com_m[i] + e->com_offset_m[i];
        }
        for (int i = 0; i < 6; ++i) {
            p->link_I[l][i] = cb_links[l].inertia_kgm2[i] * e->mass_scale * e->inertia_scale;
        }
    }
}

static void add_geom(struct cbsim_priv *p, dGeomID g, int link, int sole, const double off_l[3],
                     const dReal *R)
{
    const double *com = p->link_com[link];
    dGeomSetBody(g, p->body[link]);
    dGeomSetOffsetPosition(g, off_l[0] - com[0], off_l[1] - com[1], off_l[2] - com[2]);
    if (R != NULL) {
        dGeomSetOffsetRotation(g, R);
    }
    p->geoms[p->n_geoms++] = (robot_geom_t){g, link, sole};
}

/* Coarse collision shapes of the non-foot links, used for falls: a capsule spanning the link
 * from its origin to its farthest child joint, radius from the axial inertia of a solid
 * cylinder (I = m r^2 / 2), ends pulled in by r; a sphere (I = 2/5 m r^2) on leaf links
 * (hands, head). The small connector links between coincident joint axes (all child joints
 * at the link origin) get none. */
static void add_body_geoms(struct cbsim_priv *p)
{
    for (int l = 0; l < CB_N_LINKS && p->n_geoms < MAX_GEOMS; ++l) {
        const cb_link_desc_t *ld = &cb_links[l];
        if (is_sole_link(l)) {
            continue;
        }
        double d[3] = {0, 0, 0}, dn = 0.0;
        int n_child = 0;
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            if (cb_joints[k].parent_link != l) {
                continue;
            }
            n_child++;
            if (cb_v3_norm(cb_joints[k].origin_m) > dn) {
                dn = cb_v3_norm(cb_joints[k].origin_m);
                memcpy(d, cb_joints[k].origin_m, sizeof d);
            }
        }
        if (n_child > 0 && dn <= 1e-6) {
            continue; /* connector link */
        }
        const double *I = ld->inertia_kgm2;
        if (n_child > 0) {
            double u[3] = {d[0] / dn, d[1] / dn, d[2] / dn};
            double Iu = I[0] * u[0] * u[0] + I[1] * u[1] * u[1] + I[2] * u[2] * u[2] +
                        2.0 * (I[3] * u[0] * u[1] + I[4] * u[0] * u[2] + I[5] * u[1] * u[2]);
            double r = sqrt(2.0 * Iu / ld->mass_kg);
            double mid[3] = {0.5 * d[0], 0.5 * d[1], 0.5 * d[2]};
            double len = dn - 2.0 * r;
            if (len > 0.0) {
                dMatrix3 R;
                dRFromZAxis(R, u[0], u[1], u[2]);
                add_geom(p, dCreateCapsule(0, r, len), l, -1, mid, R);
            } else {
                add_geom(p, dCreateSphere(0, 0.5 * dn + r * 0.5), l, -1, mid, NULL);
            }
        } else {
            double r = sqrt(2.5 * (I[0] + I[1] + I[2]) / 3.0 / ld->mass_kg);
            add_geom(p, dCreateSphere(0, r), l, -1, ld->com_m, NULL);
        }
    }
}

static void add_sole_geoms(struct cbsim_priv *p)
{
    const cbsim_contact_cfg_t *c = &p->cfg.contact;
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const cb_sole_desc_t *sd = &cb_soles[s];
        if (c->sole_geom == CBSIM_SOLE_BOX) {
            add_geom(p, dCreateBox(0, sd->size_m[0], sd->size_m[1], sd->size_m[2]), sd->link, s,
                     sd->center_m, NULL);
        } else {
            for (int k = 0; k < CB_N_CONTACTS; ++k) {
                if (cb_contacts[k].link != sd->link) {
                    continue;
                }
                double o[3] = {cb_contacts[k].pos_m[0], cb_contacts[k].pos_m[1],
                               cb_contacts[k].pos_m[2] + c->sphere_radius_m};
                add_geom(p, dCreateSphere(0, c->sphere_radius_m), sd->link, s, o, NULL);
            }
        }
    }
}

static void set_body_pose(struct cbsim_priv *p, int l, const double R[9], const double o[3])
{
    double c[3];
    dMatrix3 m;
    cb_m3_mul_v(R, p->link_com[l], c);
    dBodySetPosition(p->body[l], o[0] + c[0], o[1] + c[1], o[2] + c[2]);
    to_dmat(R, m);
    dBodySetRotation(p->body[l], m);
    dBodySetLinearVel(p->body[l], 0, 0, 0);
    dBodySetAngularVel(p->body[l], 0, 0, 0);
}

/* Lowest clearance of the soles over the terrain for the given frames (negative = below). */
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

static void build_world(struct cbsim_priv *p)
{
    const cbsim_config_t *cfg = &p->cfg;
    p->world = dWorldCreate();
    cbsim_phys_world_setup(p->world, &cfg->stepper);
    p->contact_group = dJointGroupCreate(0);

    /* bodies and hinges at the zero posture: ODE hinge angles are then 0 at q = 0 */
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double zero_q[CB_N_JOINTS] = {0};
    double R[CB_N_LINKS][9], o[CB_N_LINKS][3];
    double origin[3] = {0, 0, 0};
    link_frames(zero_q, I3, origin, R, o);
    for (int l = 0; l < CB_N_LINKS; ++l) {
        const double *I = p->link_I[l];
        dMass m;
        p->body[l] = dBodyCreate(p->world);
        dMassSetParameters(&m, p->link_mass[l], 0, 0, 0, I[0], I[1], I[2], I[3], I[4], I[5]);
        dBodySetMass(p->body[l], &m);
        set_body_pose(p, l, R[l], o[l]);
        dBodySetGyroscopicMode(p->body[l], 1);
    }
    double erp, cfm;
    cbsim_soft_erp_cfm(cfg->limit_stiffness_Nm_rad, cfg->limit_damping_Nm_s_rad, H_S, &erp, &cfm);
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        const cb_joint_desc_t *j = &cb_joints[k];
        dJointID h = dJointCreateHinge(p->world, 0);
        /* body1 = child: angle and rate are the child's rotation about the axis, and
         * dJointAddHingeTorque(+tau) turns the child positively (reaction on the parent). */
        dJointAttach(h, p->body[j->child_link], p->body[j->parent_link]);
        dJointSetHingeAnchor(h, o[j->child_link][0], o[j->child_link][1], o[j->child_link][2]);
        dJointSetHingeAxis(h, j->axis[0], j->axis[1], j->axis[2]);
        if (cfg->joint_limits) {
            dJointSetHingeParam(h, dParamLoStop, j->lower_rad);
            dJointSetHingeParam(h, dParamHiStop, j->upper_rad);
            dJointSetHingeParam(h, dParamStopERP, erp);
            dJointSetHingeParam(h, dParamStopCFM, cfm);
            dJointSetHingeParam(h, dParamBounce, 0.0);
        }
        p->joint[k] = h;
    }

    /* terrain: plane through the origin rising along +x */
    double sl = cfg->ground.slope_rad;
    p->plane = dCreatePlane(0, -sin(sl), 0.0, cos(sl), 0.0);
    if (cfg->ground.block_enabled) {
        const double *bs = cfg->ground.block_size_m, *bc = cfg->ground.block_center_w;
        dMatrix3 Rb;
        p->block = dCreateBox(0, bs[0], bs[1], bs[2]);
        dGeomSetPosition(p->block, bc[0], bc[1], bc[2]);
        dRFromAxisAndAngle(Rb, 0, 0, 1, cfg->ground.block_yaw_rad);
        dGeomSetRotation(p->block, Rb);
    }
    add_sole_geoms(p);
    if (cfg->contact.body_collision) {
        add_body_geoms(p);
    }

    /* initial posture, placed on (or hung above) the terrain */
    double q0[CB_N_JOINTS];
    memcpy(q0, cfg->q0_rad, sizeof q0);
    if (cfg->adapt_ankles_to_slope) {
        q0[CB_J_R_ANKLE_FLEX] -= sl;
        q0[CB_J_L_ANKLE_FLEX] -= sl;
    }
    double base[3] = {cfg->base_xy_w[0], cfg->base_xy_w[1], 0.0};
    link_frames(q0, I3, base, R, o);
    double lift;
    if (cfg->mount == CBSIM_MOUNT_HUNG) {
        lift = cfg->hang_clearance_m - sole_clearance(&cfg->ground, R, o);
    } else {
        /* start at the static sink m g / (n k) of the 8 sole corners */
        double sink = CB_TOTAL_MASS_KG * CB_GRAVITY_M_S2 / (8.0 * cfg->contact.stiffness_N_m);
        lift = cfg->drop_height_m - sink - sole_clearance(&cfg->ground, R, o);
    }
    base[2] = lift;
    link_frames(q0, I3, base, R, o);
    for (int l = 0; l < CB_N_LINKS; ++l) {
        set_body_pose(p, l, R[l], o[l]);
    }
    if (cfg->mount == CBSIM_MOUNT_HUNG) {
        p->hanger = dJointCreateFixed(p->world, 0);
        dJointAttach(p->hanger, p->body[0], 0);
        dJointSetFixed(p->hanger);
        dJointSetFeedback(p->hanger, &p->hanger_fb);
    }
    cbsim_phys_surface(&p->surface, &cfg->contact, H_S);
}

/* ---- state readout ----------------------------------------------------------------------- */

static void link_point_w(const struct cbsim_priv *p, int l, const double pl[3], double pw[3],
                         double vw[3])
{
    const double *c = p->link_com[l];
    dVector3 r;
    dBodyGetRelPointPos(p->body[l], pl[0] - c[0], pl[1] - c[1], pl[2] - c[2], r);
    for (int i = 0; i < 3; ++i) {
        pw[i] = r[i];
    }
    if (vw != NULL) {
        dBodyGetRelPointVel(p->body[l], pl[0] - c[0], pl[1] - c[1], pl[2] - c[2], r);
        for (int i = 0; i < 3; ++i) {
            vw[i] = r[i];
        }
    }
}

static void imu_state(const struct cbsim_priv *p, double pos[3], double vel[3])
{
    link_point_w(p, cb_frames[CB_F_IMU].link, cb_frames[CB_F_IMU].pos_m, pos, vel);
}

static void fill_truth(struct cbsim_priv *p)
{
    cbsim_truth_t *t = &p->truth;
    const cbsim_config_t *cfg = &p->cfg;
    static const double zero3[3] = {0, 0, 0};
    memset(t, 0, sizeof *t);
    t->t_us = p->step * CB_JOINT_PERIOD_US;
    t->t_s = (double)t->t_us * 1e-6;

    dBodyID b0 = p->body[0];
    link_point_w(p, 0, zero3, t->base_pos_w, t->base_vel_w);
    const dReal *qu = dBodyGetQuaternion(b0);
    for (int i = 0; i < 4; ++i) {
        t->base_quat_w[i] = qu[i];
    }
    from_dmat(dBodyGetRotation(b0), t->base_R_w);
    const dReal *w0 = dBodyGetAngularVel(b0);
    for (int i = 0; i < 3; ++i) {
        t->base_omega_w[i] = w0[i];
    }
    cb_m3t_mul_v(t->base_R_w, t->base_omega_w, t->base_omega_b);

    double maxerr = 0.0;
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        t->q_rad[k] = dJointGetHingeAngle(p->joint[k]);
        t->dq_rad_s[k] = dJointGetHingeAngleRate(p->joint[k]);
        t->tau_Nm[k] = p->tau[k];
        if (p->hyd != NULL) {
            t->supply_flow_m3_s[k] = p->hyd_out[k].supply_flow_m3_s;
            t->hyd_power_W += p->hyd_out[k].supply_Pa * p->hyd_out[k].supply_flow_m3_s;
        }
        dVector3 a1, a2;
        dJointGetHingeAnchor(p->joint[k], a1);
        dJointGetHingeAnchor2(p->joint[k], a2);
        double e[3] = {a1[0] - a2[0], a1[1] - a2[1], a1[2] - a2[2]};
        maxerr = fmax(maxerr, cb_v3_norm(e));
    }
    t->max_joint_error_m = maxerr;

    double M = 0.0, ek = 0.0, ep = 0.0;
    for (int l = 0; l < CB_N_LINKS; ++l) {
        const dReal *x = dBodyGetPosition(p->body[l]);
        const dReal *v = dBodyGetLinearVel(p->body[l]);
        const dReal *w = dBodyGetAngularVel(p->body[l]);
        double m = p->link_mass[l];
        double Rl[9], wb[3], ww[3], wl[3];
        const double *I = p->link_I[l];
        M += m;
        for (int i = 0; i < 3; ++i) {
            t->com_w[i] += m * x[i];
            t->com_vel_w[i] += m * v[i];
            ww[i] = w[i];
        }
        from_dmat(dBodyGetRotation(p->body[l]), Rl);
        cb_m3t_mul_v(Rl, ww, wl);
        wb[0] = I[0] * wl[0] + I[3] * wl[1] + I[4] * wl[2];
        wb[1] = I[3] * wl[0] + I[1] * wl[1] + I[5] * wl[2];
        wb[2] = I[4] * wl[0] + I[5] * wl[1] + I[2] * wl[2];
        ek += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
              0.5 * (wl[0] * wb[0] + wl[1] * wb[1] + wl[2] * wb[2]);
        ep += m * CB_GRAVITY_M_S2 * x[2];
    }
    for (int i = 0; i < 3; ++i) {
        t->com_w[i] /= M;
        t->com_vel_w[i] /= M;
    }
    t->energy_kin_J = ek;
    t->energy_pot_J = ep;

    /* contacts: forces of the step just taken (feedback f1 = force on the robot body) */
    double fz_sum = 0.0, cop_acc[3] = {0, 0, 0};
    double sole_fn[CB_N_SOLES] = {0}, sole_acc[CB_N_SOLES][3] = {{0}};
    double sole_mo[CB_N_SOLES][3] = {{0}}; /* sum of pos x f per sole (about the world origin) */
    t->n_contacts = p->n_contacts;
    for (int c = 0; c < p->n_contacts; ++c) {
        const dContactGeom *cg = &p->contact[c].geom;
        const dJointFeedback *fb = &p->contact_fb[c];
        const robot_geom_t *rg = &p->geoms[p->contact_geom[c]];
        double f[3] = {fb->f1[0], fb->f1[1], fb->f1[2]};
        double n[3] = {cg->normal[0], cg->normal[1], cg->normal[2]};
        double fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
        int corner = -1;
        for (int i = 0; i < 3; ++i) {
            t->total_contact_force_w[i] += f[i];
        }
        fz_sum += fn;
        for (int i = 0; i < 3; ++i) {
            cop_acc[i] += fn * cg->pos[i];
        }
        if (rg->sole >= 0) {
            int s = rg->sole;
            double pl[3], d[3], Rl[9], best = 0.03;
            for (int i = 0; i < 3; ++i) {
                t->sole_force_w[s][i] += f[i];
                sole_acc[s][i] += fn * cg->pos[i];
            }
            sole_fn[s] += fn;
            {
                double pos[3] = {cg->pos[0], cg->pos[1], cg->pos[2]}, m[3];
                cb_v3_cross(pos, f, m);
                for (int i = 0; i < 3; ++i) {
                    sole_mo[s][i] += m[i];
                }
            }
            /* nearest preset corner in the foot frame */
            double lo[3];
            link_point_w(p, rg->link, zero3, lo, NULL);
            from_dmat(dBodyGetRotation(p->body[rg->link]), Rl);
            for (int i = 0; i < 3; ++i) {
                d[i] = cg->pos[i] - lo[i];
            }
            cb_m3t_mul_v(Rl, d, pl);
            for (int k = 0; k < CB_N_CONTACTS; ++k) {
                if (cb_contacts[k].link != rg->link) {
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
            cbsim_contact_rec_t *r = &t->contacts[t->n_contact_rec++];
            r->link = rg->link;
            r->sole = rg->sole;
            r->corner = corner;
            r->terrain = p->contact_terrain[c];
            for (int i = 0; i < 3; ++i) {
                r->pos_w[i] = cg->pos[i];
                r->normal_w[i] = n[i];
                r->force_w[i] = f[i];
            }
            r->depth_m = cg->depth;
        }
    }
    /* where the preset corners and the soles really are: the metrics build the support
     * polygon and the controller's frame Σ_W (§IV-B) from these, not from the WBC's estimate */
    for (int k = 0; k < CB_N_CONTACTS; ++k) {
        link_point_w(p, cb_contacts[k].link, cb_contacts[k].pos_m, t->corner_pos_w[k], NULL);
    }
    for (int s = 0; s < CB_N_SOLES; ++s) {
        const cb_sole_desc_t *sd = &cb_soles[s];
        double pl[3] = {sd->center_m[0], sd->center_m[1], sd->center_m[2] - 0.5 * sd->size_m[2]};
        double Rs[9];
        link_point_w(p, sd->link, pl, t->sole_center_w[s], NULL);
        from_dmat(dBodyGetRotation(p->body[sd->link]), Rs);
        t->sole_x_w[s][0] = Rs[0];
        t->sole_x_w[s][1] = Rs[3];
        t->sole_x_w[s][2] = Rs[6];
        /* foot F/T sensor: wrench about the sole centre, M = sum (p - c) x f, foot frame */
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
    if (p->hanger != NULL) {
        for (int i = 0; i < 3; ++i) {
            t->hanger_force_w[i] = p->hanger_fb.f1[i];
            t->hanger_torque_w[i] = p->hanger_fb.t1[i];
        }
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

    /* fall detector (latched) */
    if (!p->fallen) {
        double hz = t->base_pos_w[2] - plane_height(&cfg->ground, t->base_pos_w[0]);
        int32_t reason = 0, link = -1;
        if (cfg->mount == CBSIM_MOUNT_STANDING && hz < cfg->fall_pelvis_height_m) {
            reason = 1;
        }
        for (int c = 0; c < p->n_contacts && reason == 0; ++c) {
            const robot_geom_t *rg = &p->geoms[p->contact_geom[c]];
            if (rg->sole < 0) {
                reason = 2;
                link = rg->link;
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

static void fill_sensors(struct cbsim_priv *p)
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
            f = p->hyd_out[k].sensor_force_N; /* rod cell or load pin (L2/L3, §IV-A) */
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

cb_status_t cbsim_init(cbsim_t *sim, const cbsim_config_t *cfg)
{
    if (sim == NULL || cfg == NULL) {
        return CB_ERR_ARG;
    }
    sim->p = NULL;
    sim->mj = NULL;
    cb_status_t st = validate(cfg);
    if (st != CB_OK) {
        return st;
    }
    if (cfg->actuation == CBSIM_ACT_VALVE && !cbsim_hyd_available()) {
        return CB_ERR_UNSUPPORTED;
    }
    if (cfg->engine == CBSIM_ENGINE_MUJOCO) {
        return cbsim_mj_init(sim, cfg);
    }
    struct cbsim_priv *p = calloc(1, sizeof *p);
    if (p == NULL) {
        return CB_ERR_FAULT;
    }
    p->cfg = *cfg;
    p->fall_link = -1;
    p->ode_seed = (unsigned long)cfg->seed;
    p->rng = cfg->seed ^ 0x6362736d5f726e67ULL;
    init_links(p);
    cbsim_phys_ode_acquire();
    build_world(p);
    if (cfg->actuation == CBSIM_ACT_VALVE) {
        double q[CB_N_JOINTS];
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            q[k] = dJointGetHingeAngle(p->joint[k]);
        }
        p->hyd = cbsim_hyd_create(q);
        if (p->hyd != NULL && cbsim_hyd_set_model(p->hyd, cfg->model_error.supply_Pa,
                                                  cfg->model_error.valve_bandwidth_scale) != 0) {
            cbsim_hyd_free(p->hyd);
            p->hyd = NULL;
        }
        if (p->hyd == NULL) {
            sim->p = p;
            cbsim_destroy(sim);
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
    sim->p = p;
    fill_truth(p);
    fill_sensors(p);
    return CB_OK;
}

void cbsim_destroy(cbsim_t *sim)
{
    if (sim != NULL && sim->mj != NULL) {
        cbsim_mj_destroy(sim);
        return;
    }
    if (sim == NULL || sim->p == NULL) {
        return;
    }
    struct cbsim_priv *p = sim->p;
    cbsim_hyd_free(p->hyd);
    for (int i = 0; i < p->n_geoms; ++i) {
        dGeomDestroy(p->geoms[i].g);
    }
    if (p->block != NULL) {
        dGeomDestroy(p->block);
    }
    if (p->plane != NULL) {
        dGeomDestroy(p->plane);
    }
    dJointGroupDestroy(p->contact_group);
    dWorldDestroy(p->world);
    cbsim_phys_ode_release();
    free(p);
    sim->p = NULL;
}

int cbsim_has_hydraulics(void)
{
    return cbsim_hyd_available();
}

static cb_status_t apply_hyd_fault(struct cbsim_priv *p, int j)
{
    const cbsim_valve_fault_t *v = &p->vfault[j];
    return cbsim_hyd_set_fault(p->hyd, j, p->supply_Pa, v->null_shift_frac, v->spool_stuck,
                               v->leak_scale) == 0
               ? CB_OK
               : CB_ERR_ARG;
}

cb_status_t cbsim_set_supply_Pa(cbsim_t *sim, double supply_Pa)
{
    if (sim != NULL && sim->mj != NULL) {
        return cbsim_mj_set_supply_Pa(sim, supply_Pa);
    }
    if (sim == NULL || sim->p == NULL || !isfinite(supply_Pa)) {
        return CB_ERR_ARG;
    }
    struct cbsim_priv *p = sim->p;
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

double cbsim_supply_Pa(const cbsim_t *sim)
{
    if (sim != NULL && sim->mj != NULL) {
        return cbsim_mj_supply_Pa(sim);
    }
    return sim != NULL && sim->p != NULL ? sim->p->supply_Pa : 0.0;
}

cb_status_t cbsim_set_valve_fault(cbsim_t *sim, int joint, const cbsim_valve_fault_t *f)
{
    if (sim != NULL && sim->mj != NULL) {
        return cbsim_mj_set_valve_fault(sim, joint, f);
    }
    if (sim == NULL || sim->p == NULL || joint < 0 || joint >= CB_N_JOINTS) {
        return CB_ERR_ARG;
    }
    struct cbsim_priv *p = sim->p;
    if (p->cfg.actuation != CBSIM_ACT_VALVE || p->hyd == NULL) {
        return CB_ERR_STATE;
    }
    const cbsim_valve_fault_t none = {0.0, 0, 1.0};
    p->vfault[joint] = f != NULL ? *f : none;
    return apply_hyd_fault(p, joint);
}

/* ---- step -------------------------------------------------------------------------------- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void apply_external(struct cbsim_priv *p, double t)
{
    const cbsim_config_t *cfg = &p->cfg;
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
            dBodyAddForceAtPos(p->body[u->link], p->push_f[i][0], p->push_f[i][1], p->push_f[i][2],
                               p->push_p[i][0], p->push_p[i][1], p->push_p[i][2]);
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
            p->hand_started[i] = 1; /* the palm touches where the point is now */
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
            /* press along the push direction only: f <- max(0, f.u) u */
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
            dBodyAddForceAtPos(p->body[h->link], f[0], f[1], f[2], x[0], x[1], x[2]);
        }
    }
}

static void collide(struct cbsim_priv *p)
{
    dJointGroupEmpty(p->contact_group);
    p->n_contacts = 0;
    int max = p->cfg.contact.max_contacts_per_pair;
    for (int g = 0; g < p->n_geoms; ++g) {
        dGeomID terrain[2] = {p->plane, p->block};
        for (int k = 0; k < 2 && terrain[k] != NULL; ++k) {
            int room = MAX_CONTACT_JOINTS - p->n_contacts;
            int n = cbsim_phys_collide(p->world, p->contact_group, p->geoms[g].g,
                                       p->body[p->geoms[g].link], terrain[k], &p->surface,
                                       max < room ? max : room, &p->contact[p->n_contacts],
                                       &p->contact_fb[p->n_contacts]);
            for (int i = 0; i < n; ++i) {
                p->contact_geom[p->n_contacts + i] = g;
                p->contact_terrain[p->n_contacts + i] = k;
            }
            p->n_contacts += n;
        }
    }
}

cb_status_t cbsim_step(cbsim_t *sim, const cbsim_actuation_t *in, cbsim_sensors_t *sens,
                       cbsim_truth_t *truth)
{
    if (sim != NULL && sim->mj != NULL && in != NULL) {
        return cbsim_mj_step(sim, in, sens, truth);
    }
    if (sim == NULL || sim->p == NULL || in == NULL) {
        return CB_ERR_ARG;
    }
    struct cbsim_priv *p = sim->p;
    const cbsim_config_t *cfg = &p->cfg;
    int prof = cfg->profile;
    int valve = cfg->actuation == CBSIM_ACT_VALVE;
    if (!finite_arr(valve ? in->valve_current_A : in->tau_Nm, CB_N_JOINTS)) {
        return CB_ERR_NAN;
    }
    double t = (double)(p->step * CB_JOINT_PERIOD_US) * 1e-6;
    double t0 = prof ? now_s() : 0.0, t1, t2, t3, t4;

    /* actuation at the state of the start of the step; torques are re-applied every step
     * because ODE clears its force accumulators after each step */
    if (valve) {
        for (int k = 0; k < CB_N_JOINTS; ++k) {
            double q = dJointGetHingeAngle(p->joint[k]);
            double dq = dJointGetHingeAngleRate(p->joint[k]);
            cbsim_hyd_step(p->hyd, k, H_S, in->valve_current_A[k], q, dq, &p->hyd_out[k]);
            p->tau[k] = p->hyd_out[k].tau_Nm;
        }
    } else {
        memcpy(p->tau, in->tau_Nm, sizeof p->tau);
    }
    t1 = prof ? now_s() : 0.0;
    for (int k = 0; k < CB_N_JOINTS; ++k) {
        dJointAddHingeTorque(p->joint[k], p->tau[k]);
    }
    apply_external(p, t);
    t2 = prof ? now_s() : 0.0;
    collide(p);
    t3 = prof ? now_s() : 0.0;

    dRandSetSeed(p->ode_seed); /* this instance's QuickStep constraint shuffling */
    int rc = cbsim_phys_step(p->world, &cfg->stepper, H_S);
    p->ode_seed = dRandGetSeed();
    p->step++;
    t4 = prof ? now_s() : 0.0;

    double pos[3], vel[3];
    imu_state(p, pos, vel);
    for (int i = 0; i < 3; ++i) {
        p->imu_acc_w[i] = (vel[i] - p->imu_vel_prev_w[i]) / H_S;
        p->imu_vel_prev_w[i] = vel[i];
    }
    fill_truth(p);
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
        p->prof.collision_s += t3 - t2;
        p->prof.ode_step_s += t4 - t3;
        p->prof.other_s += (t2 - t1) + (t5 - t4);
    }
    if (rc != 0) {
        return CB_ERR_FAULT;
    }
    if (!finite_arr(p->truth.base_pos_w, 3) || !finite_arr(p->truth.q_rad, CB_N_JOINTS)) {
        return CB_ERR_NAN;
    }
    return CB_OK;
}

cb_status_t cbsim_observe(const cbsim_t *sim, cbsim_sensors_t *sens, cbsim_truth_t *truth)
{
    if (sim != NULL && sim->mj != NULL) {
        return cbsim_mj_observe(sim, sens, truth);
    }
    if (sim == NULL || sim->p == NULL) {
        return CB_ERR_ARG;
    }
    if (sens != NULL) {
        *sens = sim->p->sens;
    }
    if (truth != NULL) {
        *truth = sim->p->truth;
    }
    return CB_OK;
}

cb_status_t cbsim_get_profile(const cbsim_t *sim, cbsim_profile_t *prof)
{
    if (sim != NULL && sim->mj != NULL && prof != NULL) {
        return cbsim_mj_get_profile(sim, prof);
    }
    if (sim == NULL || sim->p == NULL || prof == NULL) {
        return CB_ERR_ARG;
    }
    *prof = sim->p->prof;
    return CB_OK;
}

dWorldID cbsim_phys_world(const cbsim_t *sim)
{
    return sim->p->world;
}
dBodyID cbsim_phys_body(const cbsim_t *sim, int link)
{
    return sim->p->body[link];
}
dJointID cbsim_phys_joint(const cbsim_t *sim, int joint)
{
    return sim->p->joint[joint];
}

/* ---- live pushes (CB_PUSH, added while running) ------------------------------------------ */

cb_status_t cbsim_add_push(cbsim_t *sim, const cbsim_push_t *push, int *slot)
{
    if (sim != NULL && sim->mj != NULL && push != NULL) {
        return cbsim_mj_add_push(sim, push, slot);
    }
    if (sim == NULL || sim->p == NULL || push == NULL) {
        return CB_ERR_ARG;
    }
    struct cbsim_priv *p = sim->p;
    if (push->link < 0 || push->link >= CB_N_LINKS || !(push->duration_s > 0.0) ||
        !(push->t_start_s >= 0.0) || !finite_arr(push->force_w, 3) ||
        !finite_arr(push->point_l, 3) ||
        (push->profile != CBSIM_PROFILE_STEP && push->profile != CBSIM_PROFILE_HALF_SINE)) {
        return CB_ERR_ARG;
    }
    /* the next step evaluates forces at the current time: a start in the past starts now */
    const double now = (double)(p->step * CB_JOINT_PERIOD_US) * 1e-6;
    int k = -1;
    if (p->cfg.n_pushes < CBSIM_MAX_PUSHES) {
        k = p->cfg.n_pushes++;
    } else {
        /* reuse a slot whose push is over (it would never act again) */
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

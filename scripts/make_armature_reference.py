"""Pinocchio reference for the drives' armature: Solo-12 with a rotor inertia on every joint.

Strider's `Body::armature` is Pinocchio's `Model::armature`: it adds to the diagonal of the
joint-space inertia, so ABA, RNEA, CRBA, the inverse mass matrix, the contact-constrained
dynamics and the impulses all change, while the nonlinear effects, gravity and the links'
centroidal momentum do not. This script writes the reference file that
`tests/tests/pinocchio_reference.rs::solo12_with_armature_matches_pinocchio` reads, in the
layout of the shared Pinocchio files (`../shared/reference/README.md`) plus
`model.armature` (length nv, zero on the free-flyer's six rows) and `minv` per state.

Run: pip install pin==4.1.0 && python scripts/make_armature_reference.py URDF OUT.json
(URDF: `$STRIDER_REFERENCE_DIR/urdf/solo12.urdf`; the shipped file is
`tests/data/solo12_armature_reference.json`, seed 2026.)
"""
import hashlib
import json
import sys

import numpy as np
import pinocchio as pin

FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
N_STATES = 6
SEED = 2026


def lst(x):
    return np.asarray(x, dtype=float).tolist()


def joints(model):
    out = []
    for j in range(1, model.njoints):
        jm, Y, M = model.joints[j], model.inertias[j], model.jointPlacements[j]
        d = dict(index=j, name=model.names[j], type=jm.shortname(), parent=int(model.parents[j]),
                 idx_q=int(jm.idx_q), nq=int(jm.nq), idx_v=int(jm.idx_v), nv=int(jm.nv),
                 placement_in_parent=dict(rotation=lst(M.rotation), translation=lst(M.translation)),
                 body_inertia=dict(mass=float(Y.mass), com_in_joint_frame=lst(Y.lever),
                                   rotational_inertia_about_com=lst(Y.inertia)),
                 lower_position_limit=lst(model.lowerPositionLimit[jm.idx_q:jm.idx_q + jm.nq]),
                 upper_position_limit=lst(model.upperPositionLimit[jm.idx_q:jm.idx_q + jm.nq]),
                 effort_limit=lst(model.effortLimit[jm.idx_v:jm.idx_v + jm.nv]),
                 velocity_limit=lst(model.velocityLimit[jm.idx_v:jm.idx_v + jm.nv]))
        axis = {"JointModelRX": [1.0, 0.0, 0.0], "JointModelRY": [0.0, 1.0, 0.0], "JointModelRZ": [0.0, 0.0, 1.0]}
        if jm.shortname() in axis:
            d["axis"] = axis[jm.shortname()]
        elif jm.shortname() != "JointModelFreeFlyer":
            raise ValueError("unhandled joint type " + jm.shortname())
        out.append(d)
    return out


def feet_terms(model, data, q, v):
    """Point feet: the linear rows of each foot's jacobian in world-aligned axes, and the
    drift (the feet's classical acceleration at zero joint acceleration)."""
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    js, gs = [], []
    for f in FEET:
        fid = model.getFrameId(f)
        js.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3])
        gs.append(pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear)
    return np.vstack(js), np.concatenate(gs)


def zmp(com, dh, mass, g):
    f = dh[:3] - mass * g
    t = dh[3:]
    return [float(com[0] - (t[1] + com[2] * f[0]) / f[2]), float(com[1] + (t[0] - com[2] * f[1]) / f[2]), 0.0]


def main(urdf, out_path):
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    rng = np.random.default_rng(SEED)
    # rotor inertias of geared motors, kg·m²: different on every joint, none on the base
    arm = np.zeros(model.nv)
    arm[6:] = rng.uniform(0.5e-4, 5e-4, model.nv - 6)
    model.armature = arm
    data = model.createData()
    lo = np.clip(np.nan_to_num(model.lowerPositionLimit, neginf=-np.pi), -np.pi, np.pi)
    hi = np.clip(np.nan_to_num(model.upperPositionLimit, posinf=np.pi), -np.pi, np.pi)
    states = []
    dt = 0.01
    mass = pin.computeTotalMass(model)
    for _ in range(N_STATES):
        q = np.empty(model.nq)
        q[:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q[3:7] = quat if quat[3] >= 0 else -quat
        q[7:] = rng.uniform(lo[7:], hi[7:])
        v, tau, a = (rng.uniform(-1, 1, model.nv) for _ in range(3))
        ddq = pin.aba(model, data, q, v, tau).copy()
        tau_rnea = pin.rnea(model, data, q, v, a).copy()
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        minv = pin.computeMinverse(model, data, q).copy()
        minv = np.triu(minv) + np.triu(minv, 1).T
        nle = pin.nonLinearEffects(model, data, q, v).copy()
        grav = pin.computeGeneralizedGravity(model, data, q).copy()
        com = pin.centerOfMass(model, data, q, v, a).copy()
        vcom, acom = data.vcom[0].copy(), data.acom[0].copy()
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        hg, dhg = data.hg.vector.copy(), data.dhg.vector.copy()
        J, gamma = feet_terms(model, data, q, v)
        ddq_c = pin.forwardDynamics(model, data, q, v, tau, J, gamma, 0.0).copy()
        lam = data.lambda_c.copy()
        v_after = pin.impulseDynamics(model, data, q, v, J, 0.0, 0.0).copy()
        impulse = data.impulse_c.copy()
        # the armature is in M and nowhere else
        assert np.allclose(M @ ddq + nle, tau, atol=1e-8)
        assert np.allclose(M @ minv, np.eye(model.nv), atol=1e-8)
        assert np.allclose(M @ a + nle, tau_rnea, atol=1e-8)
        assert np.allclose(M @ ddq_c + nle, tau + J.T @ lam, atol=1e-8)
        assert np.allclose(J @ v_after, 0.0, atol=1e-8)
        states.append(dict(q=lst(q), v=lst(v), tau=lst(tau), ddq_aba=lst(ddq), a=lst(a), tau_rnea=lst(tau_rnea),
                           mass_matrix=lst(M), minv=lst(minv), nonlinear_effects=lst(nle), generalized_gravity=lst(grav),
                           com=lst(com), com_velocity=lst(vcom), com_acceleration=lst(acom),
                           centroidal_momentum=lst(hg), centroidal_momentum_rate=lst(dhg),
                           zmp_flat_ground=zmp(com, dhg, mass, model.gravity.linear),
                           contact=dict(jacobian=lst(J), drift=lst(gamma), ddq=lst(ddq_c), forces=lst(lam),
                                        impulse_v_after=lst(v_after), impulses=lst(impulse)),
                           integrate_dt=dt, q_next=lst(pin.integrate(model, q, v * dt))))
    out = dict(
        generator=dict(tool="pinocchio", version=pin.__version__, script="scripts/make_armature_reference.py", seed=SEED,
                       urdf="solo12.urdf", urdf_sha256=hashlib.sha256(open(urdf, "rb").read()).hexdigest(),
                       root_joint="JointModelFreeFlyer", armature="model.armature set before createData()"),
        conventions=dict(layouts="as ../shared/reference/README.md", contact="point feet " + str(FEET) + ", world-aligned linear rows",
                         minv="pin.computeMinverse, upper triangle mirrored"),
        model=dict(name="solo12", nq=model.nq, nv=model.nv, njoints=model.njoints, total_mass=mass,
                   joint_order=[model.names[j] for j in range(1, model.njoints)], contact_frames=FEET,
                   contact_kind="point3d", joints=joints(model), armature=lst(arm)),
        states=states,
    )
    with open(out_path, "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print(out_path, "states", N_STATES, "nv", model.nv)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])

"""A compiled env step for robosuite's OSC_POSE arm + GRIP gripper: the same physics, faster.

robosuite 1.5.1 spends about three quarters of an env step in Python that runs on each of the
25 physics substeps: the composite controller, the OSC maths in many small numpy calls, name
look-ups, and per-substep observable bookkeeping. `FastStep` computes the same thing:

    per env step:  goal = ref pose (+) scaled action        (robosuite's own Python, once)
                   gripper ctrl = GRIP(format_action(a_g))   (constant over the substeps)
    per substep:   mj_step1                                  (position + velocity stages)
                   tau = OSC(M, J, qfrc_bias, goal)          (plain loops, Cholesky inverses)
                   mj_step2                                  (actuation, acceleration, integrate)
                   observable clock; sample sensors when due (robosuite's own sensors)

The substeps run in one compiled call (`run_substeps`) that calls MuJoCo's C functions by
address, cut only where the observable clock samples robosuite's (Python) sensors; a task that
recomputes its observation from the state after the step (RobosuiteTask) samples none.

`mj_step1`/`mj_step2` around the controller are what robosuite itself does with lite_physics;
with lite_physics False robosuite runs `mj_forward` twice and then `mj_step`, whose position
and velocity stages give the same numbers. The controller inverts M and the three Lambda^-1 by
Cholesky where robosuite calls LAPACK's inv and SVD-based pinv: the same torques to ~1e-11
relative (the pinv of a positive definite matrix is its inverse; singular poses fall back to
pinv). The equivalence tests in tests/test_fast_step.py check qpos, qvel, ctrl and
observations against robosuite's own step.

What is covered exactly, and checked by `harness.env.tasks.fast_step_unsupported`: one Panda
arm on a fixed base, the BASIC composite controller with an OSC_POSE arm (fixed impedance,
delta input, world frame, no interpolation, uncoupled position/orientation, no
position/orientation limits) and a GRIP gripper, observables sampled at one rate without
delay. Anything else returns a reason and the task uses robosuite's own step.

Not maintained by the fast step (nothing in our tasks reads them): the robot's `recent_*`
history buffers (qpos, actions, torques, ee force/pose/velocity/acceleration) and the
controller's `torques` attribute.
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from harness.env.robosuite_import import import_robosuite

import_robosuite()  # before robosuite's own modules, so its start-up warnings stay quiet
# robosuite's own compiled orientation error: called from our kernel, it runs the same code.
from robosuite.utils.control_utils import orientation_error  # noqa: E402


@numba.njit(cache=True)
def _spd_inverse(a):
    """The inverse of a symmetric positive definite matrix by Cholesky (A = L L^T, then
    A^-1 = L^-T L^-1), in plain loops: no LAPACK call and its overhead for a 3x3 to 7x7 matrix.
    A matrix that is not positive definite to round-off (a singular arm pose) falls back to
    numpy's pinv, as robosuite takes it."""
    n = a.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= low[j, k] * low[j, k]
        if not d > 1e-12 * abs(a[j, j]) or not d > 0.0:
            return np.linalg.pinv(a)
        low[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= low[i, k] * low[j, k]
            low[i, j] = v / low[j, j]
    inv_low = np.zeros((n, n))  # L^-1, lower triangular
    for j in range(n):
        inv_low[j, j] = 1.0 / low[j, j]
        for i in range(j + 1, n):
            v = 0.0
            for k in range(j, i):
                v -= low[i, k] * inv_low[k, j]
            inv_low[i, j] = v / low[i, i]
    out = np.empty((n, n))  # L^-T L^-1
    for i in range(n):
        for j in range(i, n):
            v = 0.0
            for k in range(j, n):
                v += inv_low[k, i] * inv_low[k, j]
            out[i, j] = v
            out[j, i] = v
    return out


@numba.njit(cache=True)
def _matmul(a, b):
    n, m, p = a.shape[0], a.shape[1], b.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            v = a[i, k]
            for j in range(p):
                out[i, j] += v * b[k, j]
    return out


@numba.njit(cache=True)
def _matvec(a, x):
    out = np.zeros(a.shape[0])
    for i in range(a.shape[0]):
        for k in range(a.shape[1]):
            out[i] += a[i, k] * x[k]
    return out


@numba.njit(cache=True)
def osc_torques(
    site_pos,
    site_mat,
    jacp,
    jacr,
    qpos,
    qvel,
    mass_full,
    qfrc_bias,
    qpos_idx,
    qvel_idx,
    goal_pos,
    goal_ori,
    kp,
    kd,
    initial_joint,
    ctrl_low,
    ctrl_high,
):
    """OSC_POSE torques (world frame, fixed base, uncoupled), clipped to the actuator range:
    robosuite's `OperationalSpaceController.run_controller` + `Robot.control` and its
    `opspace_matrices` / `nullspace_torques`, the same maths to round-off. Where robosuite
    inverts with LAPACK (inv of M, SVD-based pinv of the three Lambda^-1), this inverts by
    Cholesky (they are symmetric positive definite away from singular poses, where pinv is the
    inverse), takes Lambda_pos^-1 and Lambda_ori^-1 as the diagonal blocks of Lambda^-1 =
    J M^-1 J^T (what robosuite computes apart), and multiplies in loops: ~20x fewer
    microseconds, the equivalence tests in tests/test_fast_step.py unchanged."""
    n = qvel_idx.shape[0]
    j_full = np.empty((6, n))
    joint_pos = np.empty(n)
    joint_vel = np.empty(n)
    mass = np.empty((n, n))
    for c in range(n):
        for r in range(3):
            j_full[r, c] = jacp[r, qvel_idx[c]]
            j_full[3 + r, c] = jacr[r, qvel_idx[c]]
        joint_pos[c] = qpos[qpos_idx[c]]
        joint_vel[c] = qvel[qvel_idx[c]]
        for r in range(n):
            mass[r, c] = mass_full[qvel_idx[r], qvel_idx[c]]
    ref_pos_vel = _matvec(jacp, qvel)
    ref_ori_vel = _matvec(jacr, qvel)

    ori_error = orientation_error(goal_ori, site_mat.copy().reshape((3, 3)))
    # The base of a fixed robot does not move: robosuite's base velocity terms are exact zeros.
    desired_force = (goal_pos - site_pos) * kp[0:3] + (-ref_pos_vel) * kd[0:3]
    desired_torque = ori_error * kp[3:6] + (-ref_ori_vel) * kd[3:6]

    mass_inv = _spd_inverse(mass)
    x = _matmul(mass_inv, j_full.T.copy())  # M^-1 J^T
    lambda_full_inv = _matmul(j_full, x)  # J M^-1 J^T
    lambda_full = _spd_inverse(lambda_full_inv)
    lambda_pos = _spd_inverse(lambda_full_inv[0:3, 0:3].copy())
    lambda_ori = _spd_inverse(lambda_full_inv[3:6, 3:6].copy())
    wrench = np.concatenate(
        (_matvec(lambda_pos, desired_force), _matvec(lambda_ori, desired_torque))
    )
    torques = _matvec(j_full.T.copy(), wrench)
    for c in range(n):
        torques[c] += qfrc_bias[qvel_idx[c]]

    # Nullspace torques towards the initial joints (joint_kp 10, critically damped):
    # N^T M (kp (q0 - q) - kv qdot), N = I - Jbar J, Jbar = M^-1 J^T Lambda.
    joint_kp = 10.0
    joint_kv = np.sqrt(joint_kp) * 2
    pose_torques = _matvec(mass, joint_kp * (initial_joint - joint_pos) - joint_kv * joint_vel)
    jbar = _matmul(x, lambda_full)
    nullspace = -_matmul(jbar, j_full)
    for c in range(n):
        nullspace[c, c] += 1.0
    torques = torques + _matvec(nullspace.T.copy(), pose_torques)
    return np.minimum(np.maximum(torques, ctrl_low), ctrl_high)


def _mujoco_c_addresses() -> tuple[int, int, int, int]:
    """Addresses of MuJoCo's own mj_step1, mj_step2, mj_jacSite and mj_fullM in the libmujoco
    that the Python bindings load: compiled code calls them directly (the bindings cost ~1-2 us
    a call, 4 calls a substep). Passed in as numbers, so the compiled kernel is cached on disk
    like the others (an address is only known at run time)."""
    import ctypes
    import glob
    import os

    (path,) = glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))[:1]
    lib = ctypes.CDLL(path)
    names = ("mj_step1", "mj_step2", "mj_jacSite", "mj_fullM")
    a, b, c, d = (ctypes.cast(getattr(lib, n), ctypes.c_void_p).value or 0 for n in names)
    return a, b, c, d


MJ_STEP1, MJ_STEP2, MJ_JAC_SITE, MJ_FULL_M = _mujoco_c_addresses()


@intrinsic
def _c_call(typingctx, address, args):
    """void f(*args) at `address` (uint64); `args` a tuple of 64-bit integers (pointers) and
    int32s, as MuJoCo's C signatures take them."""
    sig = types.void(address, args)

    def codegen(context, builder, signature, llargs):
        values = [builder.extract_value(llargs[1], i) for i in range(len(signature.args[1]))]
        fnty = ir.FunctionType(ir.VoidType(), [v.type for v in values])
        builder.call(builder.inttoptr(llargs[0], fnty.as_pointer()), values)
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True)
def run_substeps(
    mj_step1,
    mj_step2,
    mj_jac_site,
    mj_full_m,
    m_ptr,
    d_ptr,
    first,
    last,
    step1_done,
    eef_site,
    site_pos,
    site_mat,
    jacp,
    jacr,
    qpos,
    qvel,
    qm,
    mass_full,
    qfrc_bias,
    ctrl,
    qpos_idx,
    qvel_idx,
    arm_act,
    grip_act,
    grip_ctrl,
    goal_pos,
    goal_ori,
    kp,
    kd,
    initial_joint,
    ctrl_low,
    ctrl_high,
):
    """Substeps first..last-1 of one env step, what FastStep.__call__ does per substep:
    mj_step1 (not on substep `first` when `step1_done`), the OSC torques on the pose now, the
    gripper's constant ctrl, mj_step2."""
    for i in range(first, last):
        if not (i == first and step1_done):
            _c_call(mj_step1, (m_ptr, d_ptr))
        _c_call(mj_jac_site, (m_ptr, d_ptr, jacp.ctypes.data, jacr.ctypes.data, np.int32(eef_site)))
        _c_call(mj_full_m, (m_ptr, mass_full.ctypes.data, qm.ctypes.data))
        torques = osc_torques(
            site_pos,
            site_mat,
            jacp,
            jacr,
            qpos,
            qvel,
            mass_full,
            qfrc_bias,
            qpos_idx,
            qvel_idx,
            goal_pos,
            goal_ori,
            kp,
            kd,
            initial_joint,
            ctrl_low,
            ctrl_high,
        )
        for k in range(arm_act.shape[0]):
            ctrl[arm_act[k]] = torques[k]
        for k in range(grip_act.shape[0]):
            ctrl[grip_act[k]] = grip_ctrl[k]
        _c_call(mj_step2, (m_ptr, d_ptr))


class _ObservableClock:
    """robosuite's per-observable sampling clock (`Observable.update`), kept once for all the
    enabled observables, which share it when they share a rate and have no delay."""

    def __init__(self, env):
        self.env = env
        self.observables = [o for o in env._observables.values() if o._enabled]

    def shared_state(self):
        """(time since last sample, sampled, period) if every enabled observable agrees,
        else None."""
        first = self.observables[0]
        state = (first._time_since_last_sample, first._sampled, first._sampling_timestep)
        for o in self.observables:
            if (
                o._time_since_last_sample,
                o._sampled,
                o._sampling_timestep,
            ) != state or o._current_delay != 0:
                return None
        return state

    def sample(self):
        cache = self.env._obs_cache
        for o in self.observables:
            obs = np.array(o._filter(o._corrupter(o._sensor(cache))))
            o._current_observed_value = obs[0] if len(obs.shape) == 1 and obs.shape[0] == 1 else obs
            cache[o.name] = np.array(o._current_observed_value)
            o._current_delay = o._delayer()

    def write_back(self, t: float, sampled: bool) -> None:
        for o in self.observables:
            o._time_since_last_sample = t
            o._sampled = sampled


class FastStep:
    """`env.step(action)` for a supported robosuite env, returning its observation dict."""

    def __init__(self, env, observe: bool = True):
        """observe False: the step samples no sensor and returns None, for a caller that
        computes its observation from the state afterwards (RobosuiteTask.observe_state)."""
        self.env = env
        self.observe = observe
        self.n_substeps = int(env.control_timestep / env.model_timestep)
        self._bind()

    def _bind(self) -> None:
        """The current robot, controllers, observables and MjModel/MjData views: a hard reset
        builds new ones of all of them, and every reset builds new controllers."""
        env = self.env
        robot = self.robot = env.robots[0]
        cc = self.cc = robot.composite_controller
        arm = self.arm = cc.part_controllers["right"]
        self.grip = cc.part_controllers["right_gripper"]
        self.gripper_model = cc.grippers["right_gripper"]
        if dict(cc._action_split_indexes) != {"right": (0, 6), "right_gripper": (6, 7)}:
            raise ValueError(f"unexpected action split {dict(cc._action_split_indexes)}")
        self.clock = _ObservableClock(env)
        self.sim = env.sim
        self.m, self.d = env.sim.model._model, env.sim.data._data
        m, d = self.m, self.d
        self.eef_site = m.site(arm.ref_name).id
        base_site = m.site(f"{arm.naming_prefix}{arm.part_name}_center").id
        if m.body_weldid[m.site_bodyid[base_site]] != 0:
            raise ValueError("the robot base is not fixed to the world")
        self.qpos_idx = np.asarray(arm.qpos_index, dtype=np.int64)
        self.qvel_idx = np.asarray(arm.qvel_index, dtype=np.int64)
        self.arm_act = np.asarray(robot._ref_actuators_indexes_dict["right"], dtype=np.int64)
        self.grip_act = np.asarray(
            robot._ref_actuators_indexes_dict["right_gripper"], dtype=np.int64
        )
        self.arm_low = np.ascontiguousarray(m.actuator_ctrlrange[self.arm_act, 0])
        self.arm_high = np.ascontiguousarray(m.actuator_ctrlrange[self.arm_act, 1])
        self.grip_low = m.actuator_ctrlrange[self.grip_act, 0]
        self.grip_high = m.actuator_ctrlrange[self.grip_act, 1]
        self.jacp = np.zeros((3, m.nv))
        self.jacr = np.zeros((3, m.nv))
        self.mass_full = np.zeros((m.nv, m.nv))
        self.site_xpos, self.site_xmat = d.site_xpos[self.eef_site], d.site_xmat[self.eef_site]
        self.qpos, self.qvel, self.qfrc_bias, self.ctrl = d.qpos, d.qvel, d.qfrc_bias, d.ctrl
        self.qM = d.qM

    def __call__(self, action: np.ndarray) -> dict | None:
        env = self.env
        if env.done:
            raise ValueError("executing action in terminated episode")
        if env.sim is not self.sim or env.robots[0].composite_controller is not self.cc:
            self._bind()
        arm, grip = self.arm, self.grip
        clock_state = self.clock.shared_state()
        if clock_state is None:
            # observables out of step with each other: robosuite's own path
            return env.step(action)[0]
        t, sampled, period = clock_state
        dt = env.model_timestep
        m, d = self.m, self.d
        env.timestep += 1

        mujoco.mj_step1(m, d)
        if not arm.new_update:
            # Right after a reset robosuite's controller runs its first substep on the
            # kinematics it cached at reset, not on the state now: take its own path.
            self.robot.control(action, policy_step=True)
            grip_ctrl = self.ctrl[self.grip_act].copy()
            mujoco.mj_step2(m, d)
            t, sampled, due = self._tick(t, sampled, period, dt)
            if due:
                self.clock.sample()
            first, step1_done = 1, False
        else:
            # robosuite's set_goal, from the pose now; the gripper's format_action keeps state.
            arm.ref_pos[:] = self.site_xpos
            arm.ref_ori_mat[:, :] = self.site_xmat.reshape(3, 3)
            scaled = arm.scale_action(action[0:6])
            arm.goal_pos = arm.compute_goal_pos(scaled[0:3])
            arm.goal_ori = arm.compute_goal_ori(scaled[3:6])
            grip.goal_qvel = grip.scale_action(self.gripper_model.format_action(action[6:7]))
            low, high = grip.actuator_min, grip.actuator_max
            grip_ctrl = np.clip(
                0.5 * (high + low) + 0.5 * (high - low) * grip.goal_qvel,
                self.grip_low,
                self.grip_high,
            )
            first, step1_done = 0, True
        goal = (
            np.asarray(arm.goal_pos, dtype=np.float64),
            np.asarray(arm.goal_ori, dtype=np.float64),
            np.asarray(arm.kp, dtype=np.float64),
            np.asarray(arm.kd, dtype=np.float64),
            np.asarray(arm.initial_joint, dtype=np.float64),
        )
        grip_ctrl = np.asarray(grip_ctrl, dtype=np.float64)
        # The substeps run compiled, cut where the observable clock samples robosuite's sensors
        # (Python); a task that recomputes its observation after the step samples nothing.
        i = first
        while i < self.n_substeps:
            last = i
            due = False
            while last < self.n_substeps and not due:
                t, sampled, due = self._tick(t, sampled, period, dt)
                due = due and self.observe
                last += 1
            run_substeps(
                MJ_STEP1,
                MJ_STEP2,
                MJ_JAC_SITE,
                MJ_FULL_M,
                m._address,
                d._address,
                i,
                last,
                step1_done,
                self.eef_site,
                self.site_xpos,
                self.site_xmat,
                self.jacp,
                self.jacr,
                self.qpos,
                self.qvel,
                self.qM,
                self.mass_full,
                self.qfrc_bias,
                self.ctrl,
                self.qpos_idx,
                self.qvel_idx,
                self.arm_act,
                self.grip_act,
                grip_ctrl,
                *goal,
                self.arm_low,
                self.arm_high,
            )
            if due:
                self.clock.sample()
            i, step1_done = last, False
        self.clock.write_back(t, sampled)
        env.cur_time += env.control_timestep
        env.done = (env.timestep >= env.horizon) and not env.ignore_done
        return env._get_observations() if self.observe else None

    @staticmethod
    def _tick(t: float, sampled: bool, period: float, dt: float) -> tuple[float, bool, bool]:
        """One substep of robosuite's `Observable.update` on the shared clock: (t, sampled,
        whether the sensors are sampled at the end of this substep)."""
        t += dt
        due = False
        if not sampled and period >= t:
            due = sampled = True
        if t >= period:
            due = due or not sampled
            t %= period
            sampled = False
        return t, sampled, due

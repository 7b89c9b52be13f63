"""A compiled env step for robosuite's OSC_POSE arm + GRIP gripper: the same physics, faster.

robosuite 1.5.1 spends about three quarters of an env step in Python that runs on each of the
25 physics substeps: the composite controller, the OSC maths in many small numpy calls, name
look-ups, and per-substep observable bookkeeping. `FastStep` computes the same thing:

    per env step:  goal = ref pose (+) scaled action        (robosuite's own Python, once)
                   gripper ctrl = GRIP(format_action(a_g))   (constant over the substeps)
    per substep:   mj_step1                                  (position + velocity stages)
                   tau = OSC(M, J, qfrc_bias, goal)          (one numba kernel)
                   mj_step2                                  (actuation, acceleration, integrate)
                   observable clock; sample sensors when due (robosuite's own sensors)

`mj_step1`/`mj_step2` around the controller are what robosuite itself does with lite_physics;
with lite_physics False robosuite runs `mj_forward` twice and then `mj_step`, whose position
and velocity stages give the same numbers (the equivalence tests in tests/test_fast_step.py
check qpos, qvel, ctrl and observations against robosuite's own step).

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

from harness.env.robosuite_import import import_robosuite

import_robosuite()  # before robosuite's own modules, so its start-up warnings stay quiet
# robosuite's own compiled OSC helpers: called from our kernel, they run the same code.
from robosuite.utils.control_utils import nullspace_torques, opspace_matrices, orientation_error  # noqa: E402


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
    robosuite's `OperationalSpaceController.run_controller` + `Robot.control`, line for line."""
    ref_pos = site_pos.copy()
    ref_ori = site_mat.copy().reshape((3, 3))
    n = qvel_idx.shape[0]
    j_pos = np.empty((3, n))
    j_ori = np.empty((3, n))
    joint_pos = np.empty(n)
    joint_vel = np.empty(n)
    mass = np.empty((n, n))
    for c in range(n):
        j_pos[:, c] = jacp[:, qvel_idx[c]]
        j_ori[:, c] = jacr[:, qvel_idx[c]]
        joint_pos[c] = qpos[qpos_idx[c]]
        joint_vel[c] = qvel[qvel_idx[c]]
        for r in range(n):
            mass[r, c] = mass_full[qvel_idx[r], qvel_idx[c]]
    j_full = np.vstack((j_pos, j_ori))
    ref_pos_vel = np.dot(jacp, qvel)
    ref_ori_vel = np.dot(jacr, qvel)

    ori_error = orientation_error(goal_ori, ref_ori)
    position_error = goal_pos - ref_pos
    # The base of a fixed robot does not move: robosuite's base velocity terms are exact zeros.
    desired_force = position_error * kp[0:3] + (-ref_pos_vel) * kd[0:3]
    desired_torque = ori_error * kp[3:6] + (-ref_ori_vel) * kd[3:6]
    _lambda_full, lambda_pos, lambda_ori, nullspace = opspace_matrices(mass, j_full, j_pos, j_ori)
    wrench = np.concatenate((np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)))
    torques = np.dot(j_full.T, wrench) + qfrc_bias[qvel_idx]
    torques = torques + nullspace_torques(mass, nullspace, initial_joint, joint_pos, joint_vel)
    return np.minimum(np.maximum(torques, ctrl_low), ctrl_high)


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

    def __init__(self, env):
        self.env = env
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

    def __call__(self, action: np.ndarray) -> dict:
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

        kp, kd, initial_joint = arm.kp, arm.kd, np.asarray(arm.initial_joint, dtype=np.float64)
        for i in range(self.n_substeps):
            mujoco.mj_step1(m, d)
            if i == 0:
                if not arm.new_update:
                    # Right after a reset robosuite's controller runs its first substep on the
                    # kinematics it cached at reset, not on the state now: take its own path.
                    self.robot.control(action, policy_step=True)
                    grip_ctrl = self.ctrl[self.grip_act].copy()
                    mujoco.mj_step2(m, d)
                    t, sampled = self._tick(t, sampled, period, dt)
                    continue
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
            mujoco.mj_jacSite(m, d, self.jacp, self.jacr, self.eef_site)
            mujoco.mj_fullM(m, self.mass_full, d.qM)
            self.ctrl[self.arm_act] = osc_torques(
                self.site_xpos,
                self.site_xmat,
                self.jacp,
                self.jacr,
                self.qpos,
                self.qvel,
                self.mass_full,
                self.qfrc_bias,
                self.qpos_idx,
                self.qvel_idx,
                arm.goal_pos,
                arm.goal_ori,
                kp,
                kd,
                initial_joint,
                self.arm_low,
                self.arm_high,
            )
            self.ctrl[self.grip_act] = grip_ctrl
            mujoco.mj_step2(m, d)
            t, sampled = self._tick(t, sampled, period, dt)
        self.clock.write_back(t, sampled)
        env.cur_time += env.control_timestep
        env.done = (env.timestep >= env.horizon) and not env.ignore_done
        return env._get_observations()

    def _tick(self, t: float, sampled: bool, period: float, dt: float) -> tuple[float, bool]:
        """One substep of robosuite's `Observable.update` on the shared clock."""
        t += dt
        if not sampled and period >= t:
            self.clock.sample()
            sampled = True
        if t >= period:
            if not sampled:
                self.clock.sample()
            t %= period
            sampled = False
        return t, sampled

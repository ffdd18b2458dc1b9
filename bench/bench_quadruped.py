"""Quadruped bench: env + agent time per control step against stepping the
same robot in bare PyBullet, side by side in one run; reset time.

Bare PyBullet: the same URDF, ground, time step and substeps; per 20 ms
control tick one setJointMotorControlArray with the targets, then the
physics substeps.  Env + agent: per tick the needs-learning agent decides
(nl_act through cffi), the primitive set maps its choice to targets,
QuadrupedEnv.step runs the servo model, physics, sensors (IMU, range) and
task checks, and nl_quad_sense makes x and the key: everything the
training loop does (the agent decides every tick here, the worst case).

Blocks of both alternate, so machine load hits both alike, and both are
timed in this process's CPU time (time.process_time), so other processes
on a shared machine do not count; the ratio is the median over blocks.  Targets: ratio <= 1.15, reset <= 1 ms.
"""
import statistics
import sys
import tempfile
import time

import numpy as np
import pybullet

from sim.quadruped.env import QuadrupedEnv
from sim.quadruped.robot import write_urdf
from sim.quadruped.task import PrimitiveSet, Sensing
from trainer.nl import NeedsAgent, NeedsParams

TICKS = 300
BLOCKS = 7


def bare_world(env):
    """The same robot in bare PyBullet (own client)."""
    r = env.robot
    cid = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0, 0, -9.81, physicsClientId=cid)
    pybullet.setPhysicsEngineParameter(fixedTimeStep=env.dt, numSubSteps=0, physicsClientId=cid)
    plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
    pybullet.createMultiBody(0, plane, physicsClientId=cid)
    with tempfile.TemporaryDirectory() as d:
        body = pybullet.loadURDF(write_urdf(r, d), [0, 0, env.stand_height + 0.003],
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    for j in range(12):
        pybullet.resetJointState(body, j, r.rest[j], physicsClientId=cid)
    return cid, body, pybullet.saveState(physicsClientId=cid)


def main() -> int:
    env = QuadrupedEnv(action_ticks=1)
    prims = PrimitiveSet(env.robot, "leg")
    sensing = Sensing(env.robot, "leg")
    agent = NeedsAgent(NeedsParams(n_primitives=prims.count, episodes=100), seed=0)
    cid, body, bare_state = bare_world(env)
    joints = list(range(12))
    forces = list(env.robot.c.stall_torque_nm)
    # the targets the bare loop replays: an open-loop crawl
    seq = []
    t = np.array(env.robot.rest)
    for i in range(TICKS):
        if i % 5 == 0:
            t = prims.apply((2, 5, 3, 4)[(i // 5) % 4], t)
        seq.append(list(t))

    def run_bare():
        pybullet.restoreState(bare_state, physicsClientId=cid)
        t0 = time.process_time()
        for tg in seq:
            pybullet.setJointMotorControlArray(body, joints, pybullet.POSITION_CONTROL,
                                               targetPositions=tg, forces=forces,
                                               physicsClientId=cid)
            for _ in range(env.substeps):
                pybullet.stepSimulation(physicsClientId=cid)
        return (time.process_time() - t0) / TICKS

    def run_env():
        obs, _ = env.reset(seed=0)
        agent.begin_episode()
        x, key = sensing.sense(obs)
        tg = np.array(env.robot.rest)
        t0 = time.process_time()
        for _ in range(TICKS):
            prim = agent.act(key, x)
            tg = prims.apply(prim, tg)
            obs, r, term, trunc, info = env.step(tg)
            x, key = sensing.sense(obs)
            if term or trunc:
                obs, _ = env.reset()
        dt = (time.process_time() - t0) / TICKS
        agent.end_episode(key, x, failed=False)
        return dt

    run_bare(), run_env()  # warm up
    bare, full = [], []
    for _ in range(BLOCKS):
        bare.append(run_bare())
        full.append(run_env())
    ratios = [f / b for f, b in zip(full, bare)]
    n = 300
    t0 = time.process_time()
    for i in range(n):
        env.reset(seed=i)
    reset = (time.process_time() - t0) / n
    ratio = statistics.median(ratios)
    print(f"quadruped bench ({env.substeps} physics substeps per 20 ms tick, {TICKS} ticks x "
          f"{BLOCKS} alternating blocks):")
    print(f"  bare PyBullet        {1e6 * statistics.median(bare):8.1f} us CPU per control step")
    print(f"  env + agent + sense  {1e6 * statistics.median(full):8.1f} us CPU per control step")
    print(f"  ratio                {ratio:8.3f}  (target <= 1.15; blocks "
          f"{min(ratios):.3f} .. {max(ratios):.3f})")
    print(f"  reset (restoreState) {1e6 * reset:8.1f} us  (target <= 1000 us)")
    env.close()
    pybullet.disconnect(cid)
    return 0


if __name__ == "__main__":
    sys.exit(main())

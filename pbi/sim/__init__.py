"""The simulation harness: pbi's robot software put on the simulated robot.

Above the robot interface nothing knows the simulator. This package is where the two meet, as
a lab bench is: it builds a :class:`~pbi.world.sim_robot.SimRobot` for a scene and hands it to
the agent's executor (:mod:`pbi.sim.executor`), collects experience in randomised scenes
(:mod:`pbi.sim.collect`) on the episode engine (:mod:`pbi.sim.engine`: numbered jobs on a
local process pool or Ray), builds the belief a scene file states (:mod:`pbi.sim.scene_belief`),
and judges perception against the simulator's truth (:mod:`pbi.sim.perception_truth`). The
truth is used here for scoring and for clearly named debugging modes only, never by the agent.
"""

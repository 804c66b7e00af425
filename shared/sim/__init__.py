"""The DART simulation the simulator and rollout workers build on: the world (robot, scene objects,
drives with friction, paint), kinematic rollouts on a snapshot of it, and the rendered RGB-D camera."""

"""Robot: URDF model, IK (Pinocchio), trajectories (Ruckig), PyBullet sim, controller."""

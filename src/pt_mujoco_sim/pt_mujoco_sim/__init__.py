"""pt_mujoco_sim: a MuJoCo robot as a ros2_control robot, and a robot model's inverse dynamics."""

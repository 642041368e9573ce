"""ros2_control bridge: one joint of a ros2_control robot (joint_state_broadcaster, a forward
command controller) as the state and control of the pt_control loop.
"""

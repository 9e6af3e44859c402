# The parameter names of ros2_controllers' joint_trajectory_controller, read from
# https://github.com/ros-controls/ros2_controllers/blob/9c53e68c2bc4c35477f634c9e056e610da592d34/joint_trajectory_controller/src/joint_trajectory_controller_parameters.yaml
# (generate_parameter_library declarations; "__map_joints" entries are per joint, by joint name).
parameters:
  - joints
  - command_joints
  - command_interfaces
  - state_interfaces
  - allow_partial_joints_goal
  - open_loop_control
  - allow_integration_in_goal_trajectories
  - action_monitor_rate
  - interpolation_method
  - gains
  - constraints
gains.__map_joints: [p, i, d, i_clamp, ff_velocity_scale, normalize_error]
constraints: [stopped_velocity_tolerance, goal_time]
constraints.__map_joints: [trajectory, goal]
command_interfaces.subset_of: [position, velocity, acceleration, effort]
state_interfaces.subset_of: [position, velocity, acceleration]
interpolation_method.one_of: [splines, none]

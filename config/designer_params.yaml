# Parameters of the designer node (hot_ros/designer.py):
#   python -m hot_ros.designer --ros-args --params-file config/designer_params.yaml
#   (ros2 run hot_ros designer --ros-args --params-file ... on a ROS 2 install)
# 0 / -1 / empty mean "the default in config/run.yaml".
hot_designer:
  ros__parameters:
    task: torque_bolt
    budget: 0            # evaluations, calibration included
    workers: 0           # one per core
    backend: local       # serial | local | ray
    seed: 0
    output_dir: ""       # runs/TASK-sSEED
    calibration: -1
    resume: false
    reference: false     # true: publish the reference tool, no search
    design_file: ""
    timeout_s: 0.0
    frame_id: world

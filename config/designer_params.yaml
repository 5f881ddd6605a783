# Parameters of the designer node (hot_ros/designer.py):
#   install/hot_ros/lib/hot_ros/designer --ros-args --params-file config/designer_params.yaml
#   (after colcon build; ros2 run hot_ros designer ... on a ROS 2 install;
#   python -m hot_ros.designer ... from the checkout)
# 0 / -1 / empty mean "the default in config/run.yaml". Every value is checked at start:
# a wrong one (a type, a negative count, an unknown task, an existing run in output_dir
# without resume: true) stops the node, exit status 2, with the parameter named.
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
    refine: true         # stage 2 after the search; the refined, verified tool is published too
    reference: false     # true: publish the reference tool, no search
    design_file: ""
    timeout_s: 0.0
    frame_id: world
    progress_history: 10 # statuses hot/progress keeps for late subscribers (latched depth)

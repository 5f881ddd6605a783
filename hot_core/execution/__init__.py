"""A Design executed by an arm, in its task scene or in free space.

The layer above hot_core.arm (the arm: model, IK, timing, checks) and
hot_core.sim (the task scenes): the executor node and `hot execute` both call
execute_design, which is the one place where the choice between the task
scene and free space is made.
"""

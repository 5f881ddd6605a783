"""The design space: the lazy canonical DAG of a task grammar (dag.py: expansion, the exact
sweep, counting, terminals), the exact uniform sampler of spaces too large to sweep
(uniform.py) and the size estimators (estimate.py). Imports run one way: estimate -> dag ->
uniform -> paths."""
from hot_core.space.dag import (Action, Edge, Node, Space, SpaceCount, cache_dir, count_space, decode_action,
                                encode_action, space_fingerprint)

__all__ = ["Space", "SpaceCount", "Node", "Edge", "Action", "count_space", "cache_dir", "space_fingerprint",
           "encode_action", "decode_action"]

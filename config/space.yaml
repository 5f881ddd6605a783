# Design-space settings.
# Grammars up to this many head links are swept exactly (hot space; uniform terminal
# sampling from the enumeration). Larger ones (ScoopBalls, Hammer&ExtractNail: 4 heads,
# an estimated 1e8 terminals) are too big for this machine: their sizes are estimated
# (hot space --estimate N --estimator superset) and terminals are drawn exactly uniformly
# by rejection from the overlap-free superset of the grammar (hot_core/space_uniform.py).
sweep_max_head_links: 3

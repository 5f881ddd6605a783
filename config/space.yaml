# Design-space settings.
# Grammars up to this many head links are swept exactly (hot space; uniform terminal
# sampling from the enumeration). Larger ones (ScoopBalls, Hammer&ExtractNail: 4 heads,
# an estimated 1e8 terminals) are too big for this machine: their sizes are estimated
# (hot space --estimate) and terminals are drawn by a walk that is uniform over the live
# children at each step (the reference's `uniform` rollout), not uniform over terminals.
sweep_max_head_links: 3

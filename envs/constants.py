"""Names shared by the environments and the learners: observation keys, termination reasons, categories."""

OBS_KEY = "observation"  #: key of the (C, rows, cols) lattice grid in a Dict observation
MASK_KEY = "action_mask"  #: key of the int8 action mask in a Dict observation
PARALLEL_ENV = "span_parallel_v0"  #: the PettingZoo env's name (its metadata, run folders, --env of the zoo)

SUCCESS = "success"  #: an edge-contact chain links the bases and the structure stands with both arms released
COLLAPSE = "collapse"  #: a release left a structure that the stability LP finds infeasible
TRUNCATED = "truncated"  #: max_steps placements without success (truncated, not failed)
INVALID = "invalid"  #: a masked (illegal) action under invalid_action="penalize"
DEAD_END = "dead_end"  #: no arm may place anything next (when arms alternate: the acting arm)
COLLISION = "collision"  #: two arms placed overlapping blocks in the same step (decentralised env)
OVERLOADED = "overloaded"  #: a span that stands empty but falls under a case of the ``live_load`` requirement

#: Every value ``info["termination"]`` takes at an episode's end.
TERMINATIONS = (SUCCESS, COLLAPSE, TRUNCATED, INVALID, DEAD_END, COLLISION, OVERLOADED)

#: Difficulty categories of the paper: experiment 1 (any support, hexagons) and experiment 2 (hourglasses).
#: Gaps 6-7 of experiment 1 are outside the paper's two categories and are reported as "wide".
CATEGORIES_EXP1 = {"easy": (1, 2), "hard": (3, 5), "wide": (6, 7)}
#: Experiment 2 categories (the paper's section 4.2.1).
CATEGORIES_EXP2 = {"easy": (1, 4), "intermediate": (5, 7), "hard": (8, 10), "extreme": (11, 19)}
#: The wide task (``SpanHourglass-Wide-v0``): experiment 2's categories, and the gaps beyond its grid.
CATEGORIES_WIDE = {**CATEGORIES_EXP2, "beyond": (20, 30)}

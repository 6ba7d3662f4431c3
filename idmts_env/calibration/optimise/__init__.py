"""The optimisers of the calibration: one problem layout, the Whale Optimization Algorithm, its
polish and differential evolution.

- ``problem``: bounds, batched evaluators, seeds and ``OptimizeResult``;
- ``woa``: the Whale Optimization Algorithm (``minimize``, ``METHODS``);
- ``polish``: the bounded pattern search and scipy polishes (``POLISH_METHODS``);
- ``baselines``: differential evolution, the reference optimiser.
"""

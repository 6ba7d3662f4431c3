"""Stable-Baselines3 layer: training recipes (YAML), callbacks, evaluation against the
environments' baselines, and the ``idmts train`` / ``idmts evaluate`` commands.

Import the submodules (:mod:`.recipes`, :mod:`.train`, :mod:`.evaluate`, :mod:`.callbacks`);
this package itself imports nothing heavy so that the command line stays fast.
"""

"""Gymnasium environments (ids registered by :mod:`idmts_env.registration`):

- ``idmts/highway-v0`` (:mod:`idmts_env.envs.highway`): drive amid IDMTS traffic;
- ``idmts/distraction-v0`` (:mod:`idmts_env.envs.workload`): manage an IDMTS driver's
  secondary tasks;
- ``idmts/platoon-v0`` (:mod:`idmts_env.envs.platoon`): damp waves on a ring of IDMTS drivers.

Modules are imported on use, so that importing one environment does not import the others.
"""

"""The modules of the ``idmts`` command line, one per command (``idmts_env.cli`` dispatches).

Each provides ``configure_<name>(parser)`` and ``run_<name>(args) -> int`` and holds only the
flags, their checks and the printing: what a command computes lives in the library below
(``idmts calibrate`` runs ``idmts_env.calibration.run.run_calibration``, ``idmts sumo``
``idmts_env.sumo.control``, ``idmts train`` ``idmts_env.rl.train``, ...). Bad input exits
with status 2 and one line naming it.
"""

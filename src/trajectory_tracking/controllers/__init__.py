"""Controllers: one module per control law behind one interface (:mod:`.base`), named in :mod:`.registry`.

The thesis' laws (``continuous`` (2.7), ``robust`` (3.2), ``intermittent`` (4.6), ``open_loop``)
and the baselines they are compared with (``kanayama``, ``pure_pursuit``, ``mpc``).
"""

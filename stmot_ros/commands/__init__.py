"""The implementations of the ``stmot`` sub-commands, by theme; :mod:`stmot_ros.cli` builds the parser, wires
each sub-command to its function here and handles the errors.

- :mod:`stmot_ros.commands.tracking`: ``stmot track``, ``eval``, ``bench`` (MOTChallenge or KITTI folders)
- :mod:`stmot_ros.commands.bags`: ``stmot convert`` (and ``convert --bench``), ``export``, ``info``, ``reindex``
- :mod:`stmot_ros.commands.generate`: ``stmot synth``, ``demo``

Each module imports only the standard library and :mod:`stmot_ros.cli`'s small helpers at import; a command
imports what it needs when it runs (so ``stmot --help`` pays for none of them).
"""

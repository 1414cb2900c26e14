"""The behaviour-cloning policy of docs/gymnasium.md as a file for ``evaluate --policy``:
``python -m psl_repro evaluate --policy docs/examples/bc_policy.py:policy ...``.

It loads the table that docs/gymnasium.md's example saved (``BC_TABLE``, default
runs/bc.npz): per context, the demonstrated scans and the commands issued at them.
"""

import os

import numpy as np

_table = np.load(os.environ.get("BC_TABLE", "runs/bc.npz"))


def policy(observation_history, context):
    """The command of the demonstrated scan nearest to the current one (max-norm), in the goal's context."""
    scans, commands = _table[f"{context}/scans"], _table[f"{context}/commands"]
    return commands[np.abs(scans - observation_history[-1]).max(axis=1).argmin()]

"""Helpers shared by the workflow's rule scripts."""

from __future__ import annotations

import logging
from typing import Any


def log_to_rule_log(smk: Any) -> logging.Logger:
    """Send the library's progress messages (logger ``fourdface``) to the rule's log file.

    Parameters
    ----------
    smk
        The ``snakemake`` object of the rule script; its first ``log`` file is used.

    Returns
    -------
    logging.Logger
        The ``fourdface`` logger.
    """
    logger = logging.getLogger("fourdface")
    logger.setLevel(logging.INFO)
    handler = logging.FileHandler(str(smk.log[0]), mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s: %(message)s"))
    logger.addHandler(handler)
    return logger

"""Helpers shared by the workflow's rule scripts."""

from __future__ import annotations

import logging
from typing import Any

from fourdface.errors import FourDFaceError


class StageNotBuiltError(FourDFaceError):
    """A workflow stage whose rule exists (inputs and outputs fixed) but whose science is
    not in the library yet; the README's status table lists which stages run."""


def stage_not_built(smk: Any, stage: str, *, issue: int) -> None:
    """Stop a rule whose stage is planned but not implemented, saying so plainly.

    Parameters
    ----------
    smk
        The ``snakemake`` object of the rule script.
    stage
        What the stage does, in words.
    issue
        The issue that builds it.
    """
    raise StageNotBuiltError(
        f"rule {smk.rule}: {stage} is not built yet (issue #{issue}); the job graph is "
        "planned, but this stage cannot run until that issue lands"
    )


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

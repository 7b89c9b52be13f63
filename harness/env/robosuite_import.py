"""robosuite, imported quietly: one place, so the task and the fast step (which needs robosuite's
compiled controller helpers at import) both import it without importing each other."""

from __future__ import annotations

import logging


def import_robosuite():
    """Import robosuite without its start-up warnings about optional extras we do not use."""
    logging.getLogger("robosuite_logs").addFilter(lambda record: record.levelno >= logging.ERROR)
    import robosuite

    return robosuite

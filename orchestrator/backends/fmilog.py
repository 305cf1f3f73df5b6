"""FMI 2.0 log messages routed to their instance.

fmpy's native logger proxy keeps ONE Python logger for the process, so a single
dispatcher routes messages to instances by instance name (``SINKS``)."""
from __future__ import annotations

SINKS: dict = {}
_FMI2_LOGGER = []


def _dispatch_log(env, inst_name, status, category, message):
    sink = SINKS.get(inst_name)
    if sink is not None:
        sink.log_message(env, inst_name, status, category, message)


def shared_fmi2_logger():
    if not _FMI2_LOGGER:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        _FMI2_LOGGER.append(fmi2CallbackLoggerTYPE(_dispatch_log))
    return _FMI2_LOGGER[0]

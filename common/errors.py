"""The project's typed errors. Each message says what went wrong and what to do about it."""


class HairbotError(Exception):
    """Base of every error the project raises on purpose."""


class MessageError(HairbotError):
    """A payload on the bus is not a valid message of the expected schema.

    The one error any decoder raises, whatever was wrong (bytes, types, shapes, ranges): a service
    counts it, logs it and drops the payload.
    """


class ConfigError(HairbotError):
    """A setting is missing or out of range; the message names the key and the allowed values."""


class HardwareUnavailable(HairbotError):
    """A hardware backend was chosen but its library or device is missing; says how to fix it."""

"""Exceptions of tandem_client. The library raises; only the command line decides exit codes."""


class TandemClientError(Exception):
    """Base class of every error tandem_client raises on bad input: :class:`InputError`,
    :class:`~tandem_client.LcmError`, :class:`~tandem_client.DecodeError` (also a ``ValueError``)
    and :class:`~tandem_client.CApiError`."""


class InputError(TandemClientError):
    """A file, column or argument given to tandem_client is missing or malformed."""

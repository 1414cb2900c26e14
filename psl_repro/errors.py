"""The exception types the command line turns into a one-line message: exit status 2 for bad
usage (:class:`UsageError`), 1 for a check that failed (:class:`CheckFailed`)."""


class UsageError(Exception):
    """Bad input from the user: the CLI prints ``error: <message>`` and exits with status 2."""


class MapError(UsageError):
    """A floor plan that cannot be used; the message names the file, the key and the problem."""


class CheckFailed(Exception):
    """A check the user asked to enforce failed (``--strict-verify``, a sweep point, ``bench
    --enforce``): the CLI prints ``error: <message>`` and exits with status 1."""


class DemoError(UsageError):
    """A demonstration that failed verification, or an import file that cannot be read."""


def plain(value) -> str:
    """A value as a message shows it: numpy scalars as plain numbers (``nan``, not ``np.float64(nan)``)."""
    item = getattr(value, "item", None)
    if callable(item) and getattr(value, "ndim", None) == 0:
        value = item()
    return repr(value) if isinstance(value, str) else str(value)


class NotFittedError(ValueError, AttributeError):
    """A learner asked to predict before it learned anything (``fit``, ``partial_fit``, ``teach``
    or ``load``), as scikit-learn's ``NotFittedError``."""

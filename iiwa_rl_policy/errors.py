"""The CLI's error type (its own module, so ``python -m`` and imports share one class)."""


class UserError(Exception):
    """An error the user can fix; printed as one line, exit status 2."""

"""Placeholder for 'brdffit fit' while it is being built; replaced by its issue's work."""

HELP = "(being built)"


def add_arguments(parser) -> None:
    pass


def run(args) -> int:
    raise ValueError("'brdffit fit' is not built yet")

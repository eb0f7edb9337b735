"""Placeholder for 'brdffit render' while it is being built; replaced by its issue's work."""

HELP = "(being built)"


def add_arguments(parser) -> None:
    pass


def run(args) -> int:
    raise ValueError("'brdffit render' is not built yet")

"""Command-line tools over bags: ``waves`` (wave-elevation bags), ``play`` (publish a bag), ``plot``.

The code behind the ``floating-body`` subcommands that read or write bags; the
numbers come from :mod:`..core`, the figures from :mod:`..analysis`.
"""

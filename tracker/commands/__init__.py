"""Headless subcommands of ``bodydesk`` (no Qt).

Each module here defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``. :mod:`app.cli` builds the command line from them and from
:mod:`app.commands`; a module that is absent is simply not offered.
"""

"""Subcommands of ``bodydesk`` that may open windows (same protocol as :mod:`tracker.commands`)."""

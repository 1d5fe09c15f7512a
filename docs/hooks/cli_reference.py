"""An mkdocs hook: the CLI reference page is written from ``frametree``'s own argparse
parser at build time, so it cannot drift from the command it documents.

``cli.md`` holds the line ``<!-- frametree-cli-reference -->``; this hook replaces it
with every command's usage, arguments and options, as ``frametree COMMAND --help``
prints them at a width of 100 columns.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

MARKER = "<!-- frametree-cli-reference -->"
WIDTH = "100"


def _helps(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Each subcommand's one-line ``help=``, as the top-level ``--help`` lists it."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return {choice.dest: choice.help or "" for choice in action._choices_actions}
    return {}


def reference() -> str:
    """The markdown of every command's help, top level first."""
    from frametree._cli import _parser
    from frametree._cli_complete import subcommands

    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = WIDTH  # argparse wraps at the terminal's width; fix it for the page
    try:
        parser = _parser()
        helps = _helps(parser)
        parts = ["## frametree", "", "```text", parser.format_help().rstrip(), "```", ""]
        for name, sub in subcommands(parser).items():
            summary = helps.get(name, "").rstrip(".")
            parts += [f"## frametree {name}", "", summary[:1].upper() + summary[1:] + ".", "",
                      "```text", sub.format_help().rstrip(), "```", ""]
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved
    return "\n".join(parts)


def on_page_markdown(markdown: str, page: Any, **kwargs: Any) -> str:
    """mkdocs's hook: fill in the CLI reference on the page that asks for it."""
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, reference())

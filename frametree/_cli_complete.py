"""Shell completion for bash, zsh and fish: ``frametree completion SHELL`` prints the script.

The scripts are a few lines each that hand the words typed so far to
``frametree __complete``, which answers from the parser itself (commands, flags, the
choices of a flag) and from the scene file named on the line (``--scene``, the old
file-first spelling, ``$FRAMETREE_SCENE`` or ``./frametree.yaml``) for frame names.
So a new command or flag completes without a new script, and nothing is added to the
start of any other command: this module is imported only when completing.
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["complete", "script"]

_FRAME_FLAGS = {"--in", "--parent", "--frames", "--root"}  # flags whose value is a frame
_FILE_FLAGS = {"--scene", "-s", "-o", "--output", "--zenoh-config"}

_BASH = """\
_frametree() {
    local IFS=$'\\n'
    COMPREPLY=($(frametree __complete "${COMP_CWORD}" "${COMP_WORDS[@]:1}" 2>/dev/null))
    if [ "${COMPREPLY[0]}" = "__files__" ]; then
        COMPREPLY=($(compgen -f -- "${COMP_WORDS[COMP_CWORD]}"))
    fi
}
complete -o default -F _frametree frametree
"""
_ZSH = """\
#compdef frametree
_frametree() {
    local -a words_
    words_=("${(@f)$(frametree __complete "$((CURRENT - 1))" "${(@)words[2,-1]}" 2>/dev/null)}")
    if [ "${words_[1]}" = "__files__" ]; then
        _files
    else
        compadd -- "${(@)words_}"
    fi
}
if [ "$funcstack[1]" = "_frametree" ]; then _frametree "$@"; else compdef _frametree frametree; fi
"""
_FISH = """\
function __frametree_complete
    set -l words (commandline -opc)
    set -l current (commandline -ct)
    set -l answers (frametree __complete (math (count $words)) $words[2..-1] "$current" 2>/dev/null)
    if test "$answers[1]" = "__files__"
        __fish_complete_path "$current"
    else
        printf '%s\\n' $answers
    end
end
complete -c frametree -f -a '(__frametree_complete)'
"""


def script(shell: str) -> str:
    """The completion script of ``shell`` (``bash``, ``zsh`` or ``fish``)."""
    return {"bash": _BASH, "zsh": _ZSH, "fish": _FISH}[shell]


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The parser's subcommands by name, in the order they were added (the completion's
    and the documentation's one reading of argparse's subparsers, which it keeps nowhere public)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _names(words: list[str], *, joints: bool = False) -> list[str]:
    """The frame names (or the joint names) of the scene the line names (none when none loads)."""
    from frametree._cli_args import SCENE_ENV, SCENE_HERE

    path = None
    for k, word in enumerate(words[:-1]):
        if word in ("--scene", "-s"):
            path = words[k + 1]
        elif word.startswith("--scene="):
            path = word.split("=", 1)[1]
    if path is None:
        files = [w for w in words[1:-1] if w.endswith((".yaml", ".yml")) and os.path.isfile(w)]
        path = files[0] if files else os.environ.get(SCENE_ENV) or (SCENE_HERE if os.path.isfile(SCENE_HERE) else None)
    if path is None:
        return []
    try:
        import frametree as ft

        tree = ft.load_scene(os.path.expanduser(path))
    except Exception:  # a half-typed name, a broken file: nothing to offer, never an error at TAB
        return []
    return list(tree.joints()) if joints else list(tree)


def _candidates(parser: argparse.ArgumentParser, words: list[str], line: list[str]) -> list[str]:
    """What may come at the last of ``words`` (the word being typed, maybe empty); ``line``: every word."""
    commands = subcommands(parser)
    current = words[-1] if words else ""
    if len(words) <= 1:
        return [c for c in commands if c.startswith(current)] if not current.startswith("-") else ["--help", "--version"]
    command = commands.get(words[0])
    if command is None:
        return []
    flags = {flag: action for action in command._actions for flag in action.option_strings}
    previous = words[-2]
    action = flags.get(previous)
    if action is not None and action.nargs != 0:
        if action.choices:
            return [str(c) for c in action.choices if str(c).startswith(current)]
        if previous in _FILE_FLAGS:
            return ["__files__"]
        if previous in _FRAME_FLAGS:
            return [f for f in _names(line) if f.startswith(current)]
        if previous == "--joint":
            return [f"{j}=" for j in _names(line, joints=True) if f"{j}=".startswith(current)]
        return []
    if current.startswith("-"):
        return [flag for flag in flags if flag.startswith("--") and flag.startswith(current)]
    positionals = [a for a in command._actions if not a.option_strings and a.help is not argparse.SUPPRESS]
    choices = [str(c) for a in positionals if a.choices for c in a.choices]
    if choices:
        return [c for c in choices if c.startswith(current)]
    if any(a.dest in ("frame", "frames") for a in positionals):
        return [f for f in _names(line) if f.startswith(current)]
    return ["__files__"] if positionals else []


def complete(parser: argparse.ArgumentParser, argv: list[str]) -> int:
    """``frametree __complete INDEX WORD...``: print the candidates for word INDEX, one a line."""
    try:
        index = int(argv[0])
    except (IndexError, ValueError):
        return 2
    line = argv[1:]
    line += [""] * (index - len(line))  # the cursor past the last word: a new, empty one
    for candidate in _candidates(parser, line[:index], line):
        print(candidate)
    sys.stdout.flush()
    return 0

"""The ``frametree`` command: a thin shell over the public API.

The grammar every command shares and the exit codes are written once, in ``HELP`` (the
top-level ``--help``); the codes are mapped in ``main``, and only there. ``_parser()``
builds the whole parser (the docs' CLI reference is generated from it). The commands
live in ``_cli_query`` (where, check, tree, sample), ``_cli_edit`` (init, set, rm),
``_cli_formats`` (import, export), ``_cli_serve``, ``_cli_ros2`` (ros2-frames, ros2-echo, ros2-where) and
``_cli_complete``; graph, schema and plot are here.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

import frametree as ft
from frametree._cli_args import (SCENE_ENV, SCENE_HERE, Parser, UsageError, add_at, add_in, add_package_path, add_scene,
                                 package_dirs, settle, time_span)
from frametree._cli_edit import add_commands as _add_edit_commands
from frametree._cli_formats import add_commands as _add_format_commands
from frametree._cli_live import add_commands as _add_live_commands
from frametree._cli_ros2 import add_command as _add_ros2_command
from frametree._cli_query import add_commands as _add_query_commands
from frametree._cli_serve import ServeError
from frametree._cli_serve import add_command as _add_serve_command
from frametree._cli_text import write_utf8

EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, EXIT_SCENE, EXIT_FRAME, EXIT_SERVE = 0, 1, 2, 3, 4, 5
EXIT_MISSING, EXIT_INTERRUPTED = 6, 130

HELP = f"""\
One grammar for every command:
  --scene FILE   the scene file (default: ${SCENE_ENV}, else ./{SCENE_HERE});
                 the old file-first spellings (tree FILE, set FILE FRAME) still
                 work, with a note on stderr
  --in REF       the frame poses are expressed in (default: the frame's root)
  --at T         the time in seconds, for moving frames and joints
  --units U      deg or rad: the unit of angles typed on the line (default:
                 the file's)
  --joint N=V    a joint's position, by joint name or by the frame it moves
                 (repeatable); --clamp stops a value at the joint's limits
  --format F     the format of what the command prints or writes (import: of the
                 file it reads)
Results go to stdout (check's findings too), diagnostics to stderr.

Exit codes:
  0    success
  1    check found problems in a scene file
  2    usage: a flag unknown, missing or malformed, no scene file named, an output
       file that exists without --force, a bad token file or certificate, serve
       with a token beyond loopback without TLS
  3    a scene file (or an imported file) is missing, unreadable or invalid
  4    a frame or joint problem: unknown frame or joint, no path between frames,
       a cycle, children in the way, no data at the time asked for, a position
       outside a joint's limits
  5    serve could not start listening (port in use, unknown host, zenoh endpoint)
  6    an optional part is not installed (plot: pip install 'frametree[plot]')
  130  interrupted (Ctrl-C)

Start: frametree init robot.yaml --root world
       frametree set base --parent world --translation 0 0 1 --scene robot.yaml
       frametree where base --scene robot.yaml
Shell completion: eval "$(frametree completion bash)" (or zsh; fish: | source)
"""


def _dot_string(text: str) -> str:
    """``text`` as a DOT quoted string, kept as UTF-8 (Graphviz draws ``\\u00f6`` literally).

    Inside DOT's quotes only ``\\"`` is an escape; a backslash is doubled so that a name
    ending in one cannot swallow the closing quote, and so that it shows as one backslash in
    the label (Graphviz reads labels as escape strings).
    """
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


_MERMAID_ENTITIES = {"#": "#35;", '"': "#quot;", "<": "#lt;", ">": "#gt;", "&": "#amp;", "`": "#96;"}


def _mermaid_label(text: str) -> str:
    """``text`` inside a Mermaid ``["..."]`` label: entity codes for what Mermaid would read."""
    return "".join(_MERMAID_ENTITIES.get(c, c) for c in text)


def _cmd_graph(args: argparse.Namespace) -> int:
    scene = ft.SceneFile.open(args.scene)  # its includes: each a box of the frames it brought
    tree = scene.tree
    names = list(tree)
    edges = [(parent, name) for name in names if (parent := tree.parent(name)) is not None]
    boxes = [(f"{part.written}" + (f" as {part.prefix}" if part.prefix else ""), [n for n in names if n in part.owners])
             for part in scene.parts]
    boxed = {n for _, members in boxes for n in members}
    if args.format == "dot":
        lines = ["digraph frames {", "  rankdir=TB;"]
        lines += [f"  {_dot_string(name)};" for name in names if name not in boxed]
        for k, (label, members) in enumerate(boxes):
            lines += [f"  subgraph cluster_{k} {{", f"    label={_dot_string('include ' + label)};", "    style=dashed;"]
            lines += [f"    {_dot_string(name)};" for name in members] + ["  }"]
        lines += [f"  {_dot_string(parent)} -> {_dot_string(name)};" for parent, name in edges]
        lines.append("}")
    else:
        ids = {name: f"f{i}" for i, name in enumerate(names)}
        lines = ["graph TD"]
        lines += [f'  {ids[name]}["{_mermaid_label(name)}"]' for name in names if name not in boxed]
        for k, (label, members) in enumerate(boxes):
            lines += [f'  subgraph include{k}["include {_mermaid_label(label)}"]']
            lines += [f'    {ids[name]}["{_mermaid_label(name)}"]' for name in members] + ["  end"]
        lines += [f"  {ids[parent]} --> {ids[name]}" for parent, name in edges]
    write_utf8("\n".join(lines) + "\n")
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(ft.scene_json_schema(), indent=2))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    tree = ft.load_scene(args.scene)
    fig = ft.plot_frames(tree, relative_to=args.ref, frames=args.frames, at=args.at, trail=args.trail,
                         mesh_dir=os.path.dirname(os.path.abspath(args.scene)),
                         package_dirs=package_dirs(args.package_path))
    out = args.output or os.path.splitext(os.path.basename(args.scene))[0] + ".png"
    kind = os.path.splitext(out)[1].lower().lstrip(".")
    # No date, version or random ids in the file, so the same scene gives the same bytes.
    from matplotlib import rc_context  # (loaded already by plot_frames)

    with rc_context({"svg.hashsalt": "frametree"}):
        fig.savefig(out, dpi=args.dpi, metadata={"png": {"Software": None}, "svg": {"Date": None},
                                                  "pdf": {"CreationDate": None}}[kind])
    print(f"{out}: {fig.axes[0].get_title()}")
    return 0


def _cmd_completion(args: argparse.Namespace) -> int:
    from frametree._cli_complete import script  # (only here: no cost to other commands)

    sys.stdout.write(script(args.shell))
    return 0


def _picture(text: str) -> str:
    if os.path.splitext(text)[1].lower() not in (".png", ".svg", ".pdf"):
        raise argparse.ArgumentTypeError(f"expected a file name ending in .png, .svg or .pdf, got {text!r}")
    return text


def _parser() -> argparse.ArgumentParser:
    """The whole ``frametree`` parser, every command and flag (the docs' CLI reference reads it)."""
    parser = Parser(
        prog="frametree", formatter_class=argparse.RawDescriptionHelpFormatter, epilog=HELP,
        description="Where is a frame relative to another? Query, check and edit frametree scene files, "
                    "serve them over HTTP.")
    parser.add_argument("--version", action="version", version=f"frametree {ft.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_query_commands(sub)  # where, check, tree, sample
    _add_edit_commands(sub)  # init, set, rm

    p = sub.add_parser("graph", help="the frame graph for Graphviz (dot) or Markdown (mermaid)")
    add_scene(p, legacy="graph FILE")
    p.add_argument("--format", choices=("dot", "mermaid"), default="dot", help="what it prints (default: dot)")
    p.set_defaults(run=_cmd_graph)

    p = sub.add_parser("schema", help="the JSON Schema of scene files (for yaml-language-server)")
    p.set_defaults(run=_cmd_schema)

    p = sub.add_parser("plot", help="draw the frames as axis triads in 3-D, with their shapes and meshes "
                                    "(PNG, SVG or PDF)")
    add_scene(p, legacy="plot FILE")
    add_in(p, "the frame whose axes are the plot's", default="the root of the first --frames, or the first root")
    p.add_argument("-o", "--output", type=_picture, metavar="PICTURE",
                   help="where to write it, .png, .svg or .pdf (default: the scene's name with .png, here)")
    p.add_argument("--frames", nargs="+", metavar="FRAME", help="draw only these frames")
    p.add_argument("--dpi", type=float, default=130, help="resolution of a PNG (default: 130)")
    add_at(p)
    p.add_argument("--trail", type=time_span, metavar="START:END",
                   help="draw the path of each moving frame's origin from START to END, in seconds "
                        "(e.g. 0:2.5; --frames chooses the frames)")
    add_package_path(p, "plot")
    p.set_defaults(run=_cmd_plot)

    _add_serve_command(sub)
    _add_format_commands(sub)  # import, export
    _add_live_commands(sub)  # echo, monitor
    p = sub.add_parser("completion", help="print a shell completion script (bash, zsh or fish)", description=(
        "Print the completion script of SHELL: commands, flags, their choices and the frame names of "
        "the scene on the line. bash: eval \"$(frametree completion bash)\" in ~/.bashrc; zsh: the same "
        "in ~/.zshrc; fish: frametree completion fish > ~/.config/fish/completions/frametree.fish"),
    )
    p.add_argument("shell", choices=("bash", "zsh", "fish"))
    p.set_defaults(run=_cmd_completion)

    _add_ros2_command(sub)  # ros2-frames, ros2-echo, ros2-where
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; every error becomes one line on stderr and an exit code, here only."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["__complete"]:  # what the completion scripts call on TAB (not a command of the help)
        from frametree._cli_complete import complete

        return complete(_parser(), argv[1:])
    args = _parser().parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(args)


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """A warning as one line on stderr (frametree's name the place in their message)."""
    print(f"frametree: warning: {message}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    try:
        settle(args)
        return args.run(args)
    except UsageError as exc:
        print(f"frametree {args.command}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ServeError as exc:
        print(f"frametree serve: {exc}", file=sys.stderr)
        return EXIT_SERVE
    except ft.SceneError as exc:
        for problem in exc.problems:
            print(f"frametree: {problem}", file=sys.stderr)
        return EXIT_SCENE
    except ft.FrameTreeError as exc:
        print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_FRAME
    except BrokenPipeError:
        return EXIT_OK
    except ModuleNotFoundError as exc:  # an extra that is not installed: the message says which
        print(f"frametree: {exc}", file=sys.stderr)
        return EXIT_MISSING
    except OSError as exc:  # a save that could not be written: the old file is still there
        print(f"frametree: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_SCENE
    except RecursionError:
        print("frametree: input nested too deeply", file=sys.stderr)
        return EXIT_SCENE
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``python -m bench.yaml12 [N] [--suite DIR]``: what following YAML 1.2 costs the scene readers.

Times, for an ``N``-frame scene (20 000 by default; ``bench.scene``'s text), the fast
path, the careful path (the same text with one quoted string, which the fast path
leaves), its parts (ruamel's C compose, the YAML 1.2 grammar check of ``_strict``) and
a text only ruamel's pure-Python parser reads (one URL in flow-style metadata). With
``--suite DIR`` (the yaml-test-suite's data branch, checked out), it also counts the
suite's cases the careful reader gets wrong: error cases it accepts, and valid ones it
refuses as YAML syntax (cases with several documents apart: a scene is one).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import frametree
from frametree._scene._strict import check_grammar
from frametree._scene._yaml import load_located

from .scene import scene_text
from .timing import format_seconds, measure


def _times(n: int) -> None:
    from ruamel.yaml import YAML

    text = scene_text(n)
    texts = {"fast path (the subset)": text,
             "careful path (one quoted string)": text.replace("mesh: meshes/part10.obj", "mesh: 'meshes/part10.obj'"),
             "pure-Python parser (one URL in flow)": text.replace("mesh: meshes/part10.obj",
                                                                  "mesh: http://example.org/part10.obj")}
    with tempfile.TemporaryDirectory() as tmp:
        for what, body in texts.items():
            path = Path(tmp) / "scene.yaml"
            path.write_text(body)
            repeat = 1 if "pure" in what else 3
            seconds = measure(lambda: frametree.load_scene(path), repeat=repeat, number=1, collect=True).best
            print(f"load_scene, {n:,} frames, {what}: {format_seconds(seconds)}")
    careful = texts["careful path (one quoted string)"]
    compose = measure(lambda: YAML(typ="safe", pure=False).compose(careful), repeat=3, number=1).best
    grammar = measure(lambda: check_grammar(careful), repeat=3, number=1).best
    print(f"  of which ruamel's C compose {format_seconds(compose)}, the YAML 1.2 grammar check "
          f"{format_seconds(grammar)}")


def _suite(root: Path) -> None:
    accepted, refused, cases = [], [], 0
    for source in sorted(root.rglob("in.yaml")):
        case = source.parent
        text = source.read_bytes().decode("utf-8").removeprefix("\ufeff")
        located = load_located(text, "t.yaml")
        syntax = [p for p in located.problems if p.message.startswith(("YAML syntax", "%YAML"))]
        cases += 1
        if (case / "error").exists():
            if not located.problems:
                accepted.append(str(case.relative_to(root)))
        elif syntax and not any("single document" in p.message for p in syntax):
            refused.append(str(case.relative_to(root)))
    print(f"yaml-test-suite, {cases} cases: {len(accepted)} error cases accepted {accepted}; "
          f"{len(refused)} valid ones refused as YAML syntax {refused}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.yaml12", description=__doc__)
    parser.add_argument("frames", type=int, nargs="?", default=20_000)
    parser.add_argument("--suite", type=Path, metavar="DIR", help="the yaml-test-suite's data, to count cases")
    args = parser.parse_args(argv)
    _times(args.frames)
    if args.suite:
        _suite(args.suite)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Command line of dnsdem's particle runs.

    python -m dnsdem.dem run scene.toml [--output DIR] [--cache DIR] [--no-progress]
    python -m dnsdem.dem preset NAME [--out scene.toml]      # write a preset scene as TOML
    python -m dnsdem.dem presets                              # list the preset names

``run`` runs (or resumes, if DIR holds a checkpoint of the same scene) the scene and prints
its summary as JSON. Bad input: one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        sys.stderr.write(f"dnsdem.dem: error: {message}\n")
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m dnsdem.dem", description="dnsdem DEM runs")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="run or resume a scene")
    r.add_argument("scene", help="scene TOML file")
    r.add_argument("--output", default=None, help="output folder (default output/<name>)")
    r.add_argument("--cache", default=None, help="spin-up cache folder")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--stop-after-steps", type=int, default=None, help="stop early (resumable)")
    q = sub.add_parser("preset", help="write a preset scene as TOML")
    q.add_argument("name")
    q.add_argument("--out", default=None, help="file (default: stdout)")
    sub.add_parser("presets", help="list the preset names")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 bad input)."""
    a = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(name)s %(message)s", stream=sys.stderr
    )
    from dnsdem import config

    try:
        if a.command == "presets":
            print("\n".join(config.preset_names()))
            return 0
        if a.command == "preset":
            text = config.preset(a.name).to_toml()
            if a.out:
                with open(a.out, "w") as fh:
                    fh.write(text)
            else:
                print(text)
            return 0
        scene = config.load_scene(a.scene)
        from dnsdem.dem.simulation import Simulation

        out = a.output or f"output/{scene.scene.name}"
        res = Simulation(scene, out, cache_dir=a.cache, progress=not a.no_progress).run(
            stop_after_steps=a.stop_after_steps
        )
    except (ValueError, FileNotFoundError) as exc:
        sys.stderr.write(f"dnsdem.dem: error: {exc}\n")
        return 2
    print(
        json.dumps(
            {
                "output": str(res.output_dir),
                "time": res.time,
                "complete": res.complete,
                "wall_time": res.wall_time,
                "collisions": res.collisions,
                "largest": res.largest,
                **res.summary,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

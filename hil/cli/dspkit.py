"""``hil dsp-kit``: write the DSP kit (C99 for the DSP firmware) and build stabilizer-dsp."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def cmd_dsp_kit(args: argparse.Namespace) -> int:
    from hil.config.preset import load_preset
    from hil.dspkit import build, kit
    from hil.run.factory import nominal_model

    presets = [load_preset(p) for p in args.preset] if args.preset else None
    if args.dir is None and not args.build:
        print("hil: error: dsp-kit needs a directory to write, --build, or both",
              file=sys.stderr)
        return 2
    if args.dir is not None:
        files = kit.kit_files(presets or kit.builtin_presets(), nominal_model)
        out = Path(args.dir)
        written = kit.write_kit(out, files)
        print(f"dsp-kit: {len(written)} files in {out} (kit {kit.content_hash(files)}); "
              "docs/dsp-kit.md says how they go into the firmware")
        if args.build:
            built = build.build(out, out / "bin", sanitize=False)
            print(f"dsp-kit: built {built.exe}, {built.lib}, {built.test}")
        return 0
    built = build.ensure_built(nominal_model, presets)
    print(f"dsp-kit: built {built.exe}\n  kit sources: {built.kit_dir}\n  library: {built.lib}\n"
          f"  unit tests: {built.test}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dsp-kit", help="write the DSP kit (C99 from the DBC) and/or build stabilizer-dsp",
        description="Write the DSP's side of the wire as portable C99: cantools' pack/unpack, "
                    "generated E2E Profile 2 checks and presets, the hand-written node and "
                    "reference controllers (docs/dsp-kit.md). --build compiles stabilizer-dsp "
                    "(the kit as a Linux DSP on SocketCAN) with gcc or cc.")
    p.add_argument("dir", nargs="?", metavar="DIR", help="directory to write the kit into")
    p.add_argument("--build", action="store_true",
                   help="compile stabilizer-dsp, the ctypes library and the C unit tests "
                        "(into DIR/bin, or the cached build/dspkit/<hash>/ without DIR)")
    p.add_argument("--preset", action="append", metavar="NAME|FILE",
                   help="preset(s) to compile in (repeatable; default: every preset in "
                        "configs/presets/)")
    p.set_defaults(func=cmd_dsp_kit)

"""`hsv dialect install|check|path|uninstall`: the project's dialect for stock pymavlink tools."""
from __future__ import annotations

import sys
from pathlib import Path

HELP = ("Install the project's MAVLink dialect (hsv.xml) into this environment's pymavlink, and the "
        "ground-station mode names into ~/.pymavlink/custom_mode_map.json, so mavlogdump.py/mavgraph.py/"
        "mavloss.py --dialect=hsv and MAVProxy work (check, path, uninstall too).")


def add_arguments(p) -> None:
    p.add_argument("action", choices=("install", "check", "path", "uninstall"),
                   help="install (idempotent: says what it did), check (exit 1 if not installed or stale), "
                        "path (where the XML is and where it goes), uninstall (removes only our files)")
    p.add_argument("--no-mode-names", action="store_true",
                   help="install: leave ~/.pymavlink/custom_mode_map.json alone (MAVProxy then shows Mode(N))")
    p.add_argument("--mode-map", type=Path,
                   help="the pymavlink mode-map file to update (default ~/.pymavlink/custom_mode_map.json, "
                        "the one pymavlink reads)")
    p.add_argument("--force", action="store_true",
                   help="install: replace a different mode-name entry for MAV_TYPE_GENERIC in the mode-map file")


def main(args) -> int:
    from fcs.icd.dialect_loader import DIALECT_XML, DialectError
    from sim_bridge.tools.cli.dialect_install import DialectInstallError, install, status, uninstall
    try:
        if args.action == "path":
            st = status(args.mode_map)
            print(f"project dialect   {DIALECT_XML}")
            for v, info in st["versions"].items():
                print(f"installs as       {info['xml']}  (+ {Path(info['py']).name})")
            print(f"mode names        {st['mode_map']['path']}")
            return 0
        if args.action == "check":
            st = status(args.mode_map)
            for v, info in st["versions"].items():
                print(f"{v}: xml {'current' if info['xml_current'] else 'MISSING or stale'}, "
                      f"generated module {'current' if info['py_current'] else 'MISSING or stale'}")
            print(f"mode names in {st['mode_map']['path']}: {'present' if st['mode_map']['current'] else 'absent'}")
            if not st["ok"]:
                print("run `hsv dialect install`", file=sys.stderr)
            return 0 if st["ok"] else 1
        lines = install(not args.no_mode_names, args.mode_map, args.force) if args.action == "install" \
            else uninstall(args.mode_map)
    except (DialectInstallError, DialectError, OSError) as exc:
        print(f"hsv: error: {exc}", file=sys.stderr)
        return 1
    for line in lines:
        print(line)
    if args.action == "install":
        print("stock tools now read the dialect, e.g.: mavlogdump.py --dialect=hsv --types HSV_SENSOR "
              "logs/<run>/traffic.tlog")
    return 0

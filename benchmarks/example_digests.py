"""A digest of every example configuration's trajectory, to show that a change of the code
leaves the examples' output bitwise the same.

Run: ``python benchmarks/example_digests.py [--t-end 0.5] [--out FILE.json]`` in two
checkouts and compare the files (``python benchmarks/example_digests.py --compare A.json
B.json``). Each example runs to ``min(t_end, --t-end)`` (a few minutes in all); the digest
is a SHA-256 of the trajectory's arrays (every data variable and coordinate, in name
order), so any change of any value in any frame changes it. The configuration stored in
the file and its creation time are not part of the digest.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def digest(ds) -> str:  # type: ignore[no-untyped-def]
    h = hashlib.sha256()
    for name in sorted(ds.variables):
        values = np.ascontiguousarray(ds[name].values)
        h.update(name.encode())
        h.update(str(values.dtype).encode() + str(values.shape).encode())
        h.update(values.tobytes())
    h.update(str(ds.attrs.get("status")).encode())
    return h.hexdigest()


def run_examples(t_end: float) -> dict[str, str]:
    from mcvesicle.config import load_config
    from mcvesicle.simulate import run

    out = {}
    for path in sorted(EXAMPLES.glob("*.toml")) + sorted(EXAMPLES.glob("inference/*.toml")):
        config = load_config(path)
        config = config.replace({"numerics.t_end": min(config.numerics.t_end, t_end)})
        out[str(path.relative_to(EXAMPLES))] = digest(run(config))
        print(f"{path.name}: {out[str(path.relative_to(EXAMPLES))][:16]}", flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=0.5)
    parser.add_argument("--out", type=Path, default=Path("example_digests.json"))
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"))
    args = parser.parse_args()
    if args.compare:
        a, b = (json.loads(p.read_text()) for p in args.compare)
        differ = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
        print("bitwise the same" if not differ else "differ: " + ", ".join(differ))
        return 1 if differ else 0
    args.out.write_text(json.dumps(run_examples(args.t_end), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

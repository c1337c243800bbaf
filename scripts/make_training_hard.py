"""Build ``worlds/training_hard.json``: a harder training maze in the spirit of the paper's Fig. 11.

    python scripts/make_training_hard.py [--out worlds/training_hard.json]

The maze is ``khepsim.training_hard.training_hard_dict()`` (one winding corridor laid
out by a turtle, with two dead-end side spurs; see that module). The file is checked
(``khepsim.worldfile``) and written atomically.
"""

from __future__ import annotations

from pathlib import Path

from khepsim.atomic import write_text_atomic
from khepsim.options import OneLineParser, command
from khepsim.training_hard import training_hard_dict
from khepsim.worldfile import dumps_world, world_from_dict


@command
def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("worlds/training_hard.json"))
    args = ap.parse_args(argv)
    data = training_hard_dict()
    world_from_dict(data, source=args.out)  # raises WorldError on any problem
    write_text_atomic(args.out, dumps_world(data))
    print(f"wrote {args.out}: {len(data['checkpoints'])} gates")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

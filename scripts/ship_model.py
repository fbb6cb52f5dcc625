"""Publish a training run as a shipped model: src/snaptune/models/NAME/{model.pt, MODEL_CARD.md}.

Usage: python scripts/ship_model.py RUN_DIR|CHECKPOINT NAME --title T --command C --data D [--metric "k=v" ...]
model.pt keeps the weights and the config only (no optimiser state); the card records the
data, the command, the run length and time (from log.csv) and the metrics given.
"""

from __future__ import annotations

import argparse

from snaptune.models import ship_model, shipped_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run")
    parser.add_argument("name")
    parser.add_argument("--title", required=True)
    parser.add_argument("--command", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--metric", action="append", default=[], help="name=value, repeatable")
    args = parser.parse_args()
    metrics = dict(m.split("=", 1) for m in args.metric)
    print(ship_model(args.run, shipped_model(args.name), args.title, args.command, args.data, metrics))


if __name__ == "__main__":
    main()

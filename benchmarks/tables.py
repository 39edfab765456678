"""What the benchmark scripts share: print a table, and write it as CSV where asked (the
docs/results/ tables the README quotes)."""

from __future__ import annotations


def print_and_write(df, csv: str | None, float_format: str = "{:.4g}", title: str | None = None):
    import pandas as pd

    with pd.option_context("display.float_format", float_format.format, "display.width", 200,
                           "display.max_rows", 1000):
        if title:
            print(title)
        print(df.to_string(index=False))
    if csv:
        df.round(5).to_csv(csv, index=False)
        print(f"wrote {csv}")

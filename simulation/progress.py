"""Progress bars on stderr: tqdm's, or its widget in a notebook (tqdm.auto's choice, without the
asyncio import tqdm.auto adds to every command)."""
from __future__ import annotations

import sys
import warnings


def progress_bar(iterable=None, **options):
    """A tqdm bar on stderr that follows the terminal's width; ``options`` as tqdm's."""
    from tqdm.std import TqdmExperimentalWarning

    with warnings.catch_warnings():  # tqdm.autonotebook warns that notebook mode is experimental
        warnings.simplefilter("ignore", TqdmExperimentalWarning)
        from tqdm.autonotebook import tqdm
    return tqdm(iterable, file=sys.stderr, dynamic_ncols=True, **options)

"""Files: the dataset format, its writer and checking reader, exports for other tools, run
directories, and the one way every output is written (atomic).

``open_dataset(path)`` is the reader: lazy typed views of a dataset, or a one-line refusal.
"""

from .dataset_reader import open_dataset

__all__ = ["open_dataset"]

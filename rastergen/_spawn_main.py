"""The ``__main__`` that analysis processes spawned from a Ray task import (empty on
purpose; ``rastergen.cluster.generate.light_spawn``)."""

"""Scale-out on Ray (the optional extra ``rastergen[ray]``): ``generate --ray`` and
``sweep --ray`` run the same shards as one process, on a local Ray instance or a
cluster, and write the same bytes (docs/cluster.md)."""

from rastergen.cluster.generate import generate_on_ray
from rastergen.cluster.session import RayOptions, check_shared, import_ray, ray_session

__all__ = ["RayOptions", "check_shared", "generate_on_ray", "import_ray", "ray_session"]

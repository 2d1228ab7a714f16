"""Structural analysis (stage ``structure``): OpenSeesPy global and local FE models.

spec -> story drifts per direction (``response.global_response``) and damage fields of
every wall type on its panel grid (``components.analyse_walls``); see DESIGN.md.
Every OpenSees run happens in a worker process (``worker.in_worker``).
"""

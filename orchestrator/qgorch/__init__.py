"""qgorch: the quadgrasp orchestrator (DESIGN.md section 5). The generated message types own
the import name `quadgrasp`, so the orchestrator's package is `qgorch`.

client: PlannerClient (load, plan, snapshot over the bus, with timeouts).
"""
__version__ = "0.1.0"

"""What the benchmark scripts print about the machine they ran on (``idmts_env.provenance``)."""

from idmts_env.provenance import cpu_name, machine_line, versions

__all__ = ["cpu_name", "machine_line", "versions"]

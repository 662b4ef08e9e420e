"""dm-control tasks that replay the PETREL paper's experiments (issue: task suite; not yet built)."""

"""Built-in robot models (URDF strings generated from sourced parameter tables)."""

"""Each planner node's parameter schema (aliquot_planner.paramschema), one module per node."""

"""The CGDA planner: action library, learn / recognize / execute jobs, reports."""

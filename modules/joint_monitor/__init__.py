"""The example module to copy: a control board's joint speeds, published and remembered at their peak."""

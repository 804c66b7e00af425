"""`cgda thesis`: the experiments of the thesis's chapter 7, run through the system, beside the thesis's numbers."""

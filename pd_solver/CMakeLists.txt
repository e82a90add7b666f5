# pd_solver: to be written

# fe_solver: to be written

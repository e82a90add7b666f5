# coordinator: to be written

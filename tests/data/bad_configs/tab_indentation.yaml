gear:
	module: 0.32

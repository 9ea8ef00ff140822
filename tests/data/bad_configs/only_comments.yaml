# a config with nothing in it
# gear:
#   module: 0.32

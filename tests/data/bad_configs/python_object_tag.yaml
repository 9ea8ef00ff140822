gear:
  module: !!python/object/apply:os.system ["echo hi"]

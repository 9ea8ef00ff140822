gear:
  modul: 0.32

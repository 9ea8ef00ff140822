gear:
  module: yes

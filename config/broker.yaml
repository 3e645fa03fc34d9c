# The local broker's setup (`make broker-setup`): accounts, ACL and config in build/broker/.
# cells: the work cells that share this broker, each with its own accounts, which see only their cell.
# Empty: the installation's cell (config/common.yaml). Run `make broker-setup` again after a change.
cells: []

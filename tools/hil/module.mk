# `make key`: the robot key for command authentication (docs/lcm.md "Command authentication"):
# 32 random bytes, hex, mode 0600, at ${XDG_CONFIG_HOME:-~/.config}/cb-balance/robot.key (or
# $CB_ROBOT_KEY). Kept if it exists (KEY_FORCE=1 replaces it). Outside the tree, never logged.
.PHONY: key
key:
	@python3 tools/hil/cbauth.py key $(if $(KEY_FORCE),--force)

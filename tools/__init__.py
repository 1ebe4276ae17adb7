"""cbtools: the CB balance project's Python tools (HIL driver, campaigns, CAN and LCM decoders,
model and linkage generators, MCU image checks).

Installed editable into the project's virtualenv by tools/setup.sh (`pip install -e tools`), so
`from cbtools.hil import metrics` works from any directory and the scripts under tools/ run as
`.venv/bin/python tools/hil/run.py ...` without touching sys.path. See docs/dev/tools.md.
"""

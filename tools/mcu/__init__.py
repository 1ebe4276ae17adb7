"""cbtools.mcu"""

"""cbtools.hil"""

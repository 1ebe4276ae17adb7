"""cbtools.stack"""

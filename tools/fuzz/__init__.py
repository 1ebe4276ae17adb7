"""cbtools.fuzz"""

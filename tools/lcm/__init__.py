"""cbtools.lcm"""

"""swarm.optimize"""

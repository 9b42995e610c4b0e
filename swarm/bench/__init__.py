"""swarm.bench"""

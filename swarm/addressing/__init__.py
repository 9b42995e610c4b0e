"""swarm.addressing"""

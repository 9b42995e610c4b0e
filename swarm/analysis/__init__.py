"""swarm.analysis"""

"""swarm.scenario"""

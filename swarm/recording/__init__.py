"""swarm.recording"""

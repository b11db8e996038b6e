"""uavguide.mission"""

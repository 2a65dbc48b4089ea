"""The pipeline's stages: one module per stage, each reading upstream folders and writing only its own.

The ordered list of stages is :data:`lfhcp_data.stages.registry.PIPELINE`.
"""

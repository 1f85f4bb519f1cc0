"""The pydantic schemas that the services and the API share (``Create`` / ``Public``).

They sit below the API: services take and return them, routes only name them.
"""

"""Missions the station runs itself: the mission file (:mod:`gcs.mission.spec`), the runner
that flies it as an asyncio task of the server (:mod:`gcs.mission.runner`), and `gcs mission`
(:mod:`gcs.mission.cli`)."""

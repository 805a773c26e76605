"""bodydesk's Qt GUI. It only shows what the engine (:mod:`tracker`) returns."""

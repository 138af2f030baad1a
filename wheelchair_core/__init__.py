"""The pure pieces shared by the env and the controllers: errors, the chair summary, the phase
plane. Imports neither MuJoCo nor Gymnasium, so ``import controllers`` loads neither."""

"""The submitting user's name on every run (shown in the archive).

Runs archived before this revision keep a null owner: who submitted them
was not recorded.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15 13:00:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('runs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('owner', sa.String(length=100), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('runs', schema=None) as batch_op:
        batch_op.drop_column('owner')
